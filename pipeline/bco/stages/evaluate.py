"""Stage `evaluate`: average return over many episodes, and the normalised score: against the
domain's expert, or, without one, against the demonstrator and a random policy measured here."""

from __future__ import annotations

import numpy as np

from bco.envs import EnvInfo
from bco.models import Model
from bco.rollout import run_episodes
from bco.settings import EvaluateSettings
from bco.types import (
    REFERENCE_DEMONSTRATOR,
    EpisodeReturns,
    Evaluation,
    ExpertReference,
    ProgressFn,
)


def evaluate(
    policy: Model,
    settings: EvaluateSettings,
    reference: ExpertReference | None,
    *,
    deterministic: bool = True,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> tuple[EpisodeReturns, Evaluation]:
    """Mean return and standard error over `episodes` episodes started from seeds seed + i;
    without a reference, the random policy's return on the same start states beside it."""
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
    random = None if reference is None else reference.random_return
    if reference is None:
        random = random_return(policy.env, settings, workers=workers)
    result = Evaluation(
        env_id=policy.env.env_id,
        episodes=int(episodes),
        seed=seed,
        deterministic=deterministic,
        mean_return=mean,
        stderr_return=stderr(returns),
        mean_length=float(lengths.mean()),
        expert_return=None if reference is None else reference.measured_expert,
        random_return=random,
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


def random_return(env: EnvInfo, settings: EvaluateSettings, *, workers: int = 1) -> float:
    """The uniform random policy's mean return from the evaluation's start states."""
    eps = run_episodes(
        env, None, settings.episodes, settings.seed, deterministic=False, workers=workers
    )
    return float(np.mean([e.total_return for e in eps]))


def demonstrator_reference(
    env: EnvInfo, demonstrator_return: float, settings: EvaluateSettings, *, workers: int = 1
) -> ExpertReference:
    """Scores as the share of the demonstrator's return, (R - R_random) / (R_demo - R_random),
    the random policy measured from the evaluation's start states."""
    random = random_return(env, settings, workers=workers)
    return ExpertReference(demonstrator_return, random, env.env_id, kind=REFERENCE_DEMONSTRATOR)
