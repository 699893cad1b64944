"""Stage `evaluate`: average return over many episodes, and the normalised score."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bco import seeds
from bco.errors import BcoError
from bco.models import Model
from bco.rollout import run_episodes
from bco.types import EpisodeReturns, Evaluation, ExpertReference, ProgressFn


@dataclass(frozen=True)
class EvaluateSettings:
    """How a policy is scored."""

    episodes: int = 100
    """Evaluation episodes (the paper used 5000)."""
    seed: int = seeds.EVALUATION_SEED
    """Episode i starts from reset(seed + i)."""
    deterministic: bool = True
    """Take the most likely action (the mode) rather than sampling."""


def evaluate(
    policy: Model,
    settings: EvaluateSettings,
    reference: ExpertReference | None,
    *,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> tuple[EpisodeReturns, Evaluation]:
    """Mean return and standard error over `episodes` episodes started from seeds seed + i."""
    episodes, seed = settings.episodes, settings.seed
    if episodes <= 0:
        raise BcoError(f"--episodes must be positive, got {episodes}")
    eps = run_episodes(
        policy.env, policy, episodes, seed, deterministic=settings.deterministic,
        workers=workers, progress=progress,
    )  # fmt: skip
    returns = np.array([e.total_return for e in eps])
    lengths = np.array([e.length for e in eps])
    mean = float(returns.mean())
    result = Evaluation(
        env_id=policy.env.env_id,
        episodes=int(episodes),
        seed=seed,
        deterministic=settings.deterministic,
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
