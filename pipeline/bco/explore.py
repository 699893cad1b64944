"""Stage `explore`: the pre-demonstration interactions I_pre of a uniformly random policy."""

from __future__ import annotations

from bco.artifacts import Transitions
from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.rollout import ProgressFn, collect_steps

RANDOM_POLICY = "random"


def explore(
    spec: EnvSpec, steps: int, seed: int, workers: int = 1, progress: ProgressFn | None = None
) -> Transitions:
    """`steps` transitions (s, a, s', r) of uniform random actions, reproducible from `seed`."""
    if steps <= 0:
        raise BcoError(f"--steps must be positive, got {steps}")
    info = spec.describe()
    t = collect_steps(
        info, None, steps, seed, label=RANDOM_POLICY, workers=workers, progress=progress
    )
    t.meta = {"seed": seed, "steps": steps, "policy": RANDOM_POLICY}
    return t
