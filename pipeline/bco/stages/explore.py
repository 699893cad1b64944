"""Stage `explore`: the pre-demonstration interactions I_pre of a uniformly random policy."""

from __future__ import annotations

from dataclasses import dataclass

from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.rollout import random_steps
from bco.types import ProgressFn, Transitions

RANDOM_POLICY = "random"


@dataclass(frozen=True)
class ExploreSettings:
    """How much random interaction to gather."""

    steps: int = 1000
    """Number of environment interactions, |I_pre|."""
    seed: int = 0
    """Random seed; same seed and inputs, same bytes."""


def explore(
    spec: EnvSpec,
    settings: ExploreSettings,
    *,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> Transitions:
    """`steps` transitions (s, a, s', r) of uniform random actions, reproducible from `seed`."""
    if settings.steps <= 0:
        raise BcoError(f"--steps must be positive, got {settings.steps}")
    info = spec.describe()
    t = random_steps(
        info, settings.steps, settings.seed, label=RANDOM_POLICY, workers=workers,
        progress=progress,
    )  # fmt: skip
    t.meta = {"seed": settings.seed, "steps": settings.steps, "policy": RANDOM_POLICY}
    return t
