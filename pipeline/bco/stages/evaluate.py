"""Stage `evaluate`: average return over many episodes, and the normalised score."""

from __future__ import annotations

import numpy as np

from bco.models import Model
from bco.rollout import run_episodes
from bco.settings import EvaluateSettings
from bco.types import EpisodeReturns, Evaluation, ExpertReference, ProgressFn


def evaluate(
    policy: Model,
    settings: EvaluateSettings,
    reference: ExpertReference | None,
    *,
    deterministic: bool = True,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> tuple[EpisodeReturns, Evaluation]:
    """Mean return and standard error over `episodes` episodes started from seeds seed + i."""
    episodes, seed = settings.episodes, settings.seed
    eps = run_episodes(
        policy.env,
        policy,
        episodes,
        seed,
        deterministic=deterministic,
        workers=workers,
        progress=progress,
    )
    returns = np.array([e.total_return for e in eps])
    lengths = np.array([e.length for e in eps])
    mean = float(returns.mean())
    result = Evaluation(
        env_id=policy.env.env_id,
        episodes=int(episodes),
        seed=seed,
        deterministic=deterministic,
        mean_return=mean,
        stderr_return=stderr(returns),
        mean_length=float(lengths.mean()),
        expert_return=None if reference is None else reference.expert_return,
        random_return=None if reference is None else reference.random_return,
        normalized_score=None if reference is None else reference.normalize(mean),
    )
    seed_column = np.array([e.seed for e in eps])
    table = EpisodeReturns(
        policy.env, seed_column, returns, lengths, meta={"seed": seed}, episodes=eps
    )
    return table, result


def stderr(values: np.ndarray) -> float:
    """Standard error of the mean (sample standard deviation); 0 for a single value."""
    return float(values.std(ddof=1) / np.sqrt(len(values))) if len(values) > 1 else 0.0
