"""Stage `evaluate`: average return over many episodes, and the normalised score."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.artifacts import EpisodeReturns
from bco.errors import BcoError
from bco.expert import ExpertReference
from bco.models import Model
from bco.rollout import ProgressFn, run_episodes


def evaluate(
    policy: Model,
    episodes: int,
    seed: int,
    reference: ExpertReference | None,
    deterministic: bool = True,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> tuple[EpisodeReturns, dict[str, Any]]:
    """Mean return and standard error over `episodes` episodes started from seeds seed + i."""
    if episodes <= 0:
        raise BcoError(f"--episodes must be positive, got {episodes}")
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
    stderr = float(returns.std(ddof=1) / np.sqrt(len(returns))) if len(returns) > 1 else 0.0
    metrics: dict[str, Any] = {
        "env_id": policy.env.env_id,
        "episodes": int(episodes),
        "seed": seed,
        "deterministic": deterministic,
        "mean_return": float(returns.mean()),
        "stderr_return": stderr,
        "mean_length": float(lengths.mean()),
        "expert_return": None,
        "random_return": None,
        "normalized_score": None,
    }
    if reference is not None:
        metrics["expert_return"] = reference.expert_return
        metrics["random_return"] = reference.random_return
        metrics["normalized_score"] = reference.normalize(float(returns.mean()))
    seeds = np.array([e.seed for e in eps])
    table = EpisodeReturns(policy.env, seeds, returns, lengths, meta={"seed": seed}, episodes=eps)
    return table, metrics
