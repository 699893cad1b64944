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
    """`steps` transitions (s, a, s', r) of uniform random actions, each held for
    `action_repeat` steps, reproducible from `seed`."""
    info = spec.describe()
    t = random_steps(
        info,
        settings.steps,
        settings.seed,
        label=RANDOM_POLICY,
        action_repeat=settings.action_repeat,
        workers=workers,
        progress=progress,
    )
    t.meta = {"seed": settings.seed, "steps": settings.steps, "policy": RANDOM_POLICY}
    if settings.action_repeat != 1:  # the paper's exploration keeps the file it always had
        t.meta["action_repeat"] = settings.action_repeat
    return t
