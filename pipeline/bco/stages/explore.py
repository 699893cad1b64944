"""Stage `explore`: the pre-demonstration interactions I_pre of a uniformly random policy."""

from __future__ import annotations

from bco.envs import EnvSpec
from bco.rollout import random_steps
from bco.settings import ExploreSettings
from bco.types import ProgressFn, Transitions

RANDOM_POLICY = "random"


def explore(
    spec: EnvSpec,
    settings: ExploreSettings,
    *,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> Transitions:
    """`steps` transitions (s, a, s', r) of random actions with uniform marginals (colored noise
    where `noise_exponent` > 0), each held for `action_repeat` steps, reproducible from `seed`."""
    info = spec.describe()
    t = random_steps(
        info,
        settings.steps,
        settings.seed,
        label=RANDOM_POLICY,
        action_repeat=settings.action_repeat,
        noise_exponent=settings.noise_exponent,
        workers=workers,
        progress=progress,
    )
    t.meta = {"seed": settings.seed, "steps": settings.steps, "policy": RANDOM_POLICY}
    # The paper's exploration (independent draws, no repeat) keeps the file it always had.
    if settings.action_repeat != 1:
        t.meta["action_repeat"] = settings.action_repeat
    if settings.noise_exponent != 0:
        t.meta["noise_exponent"] = settings.noise_exponent
    return t
