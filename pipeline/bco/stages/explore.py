"""Stage `explore`: the pre-demonstration interactions I_pre of a uniformly random policy."""

from __future__ import annotations

from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.rollout import random_steps
from bco.settings import ExploreSettings
from bco.types import ProgressFn, RandomExploration, Transitions

RANDOM_POLICY = "random"


def explore(
    spec: EnvSpec,
    settings: ExploreSettings,
    *,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> Transitions:
    """`steps` transitions (s, a, s', r) of random actions with uniform marginals (colored noise
    where `noise_exponent` > 0), each held for `action_repeat` steps, each episode's scaled by
    its own amplitude (`min_amplitude` < 1), reproducible from `seed`."""
    info = spec.describe()
    if settings.min_amplitude < 1 and info.action_space.is_discrete:
        raise BcoError(
            f"explore.min_amplitude {settings.min_amplitude:g} scales continuous actions; "
            f"{spec.env_id}'s are discrete (leave it at 1)"
        )
    exploration = RandomExploration.of(settings)
    t = random_steps(
        info,
        settings.steps,
        settings.seed,
        label=RANDOM_POLICY,
        exploration=exploration,
        workers=workers,
        progress=progress,
    )
    # The paper's exploration (independent draws, no repeat) keeps the file it always had.
    meta = {"seed": settings.seed, "steps": settings.steps, "policy": RANDOM_POLICY}
    t.meta = {**meta, **exploration.changed()}
    return t
