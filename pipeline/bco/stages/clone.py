"""Stage `behavioral-clone`: the imitation policy pi(a | s) by maximum likelihood."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.models import INPUT_STATE, ROLE_POLICY, Architecture, Model, TrainConfig
from bco.settings import Weighting, choices
from bco.types import EpochFn, InferredActions

WEIGHTINGS = choices(Weighting)


def sample_weights(
    inferred: InferredActions, weighting: str, drop_fraction: float
) -> np.ndarray | None:
    """Per demo transition, how much its inferred action counts in cloning: all alike (none,
    the paper's), its confidence, or 0 for the `drop_fraction` most uncertain and 1 else."""
    if weighting not in WEIGHTINGS:
        raise BcoError(f"unknown weighting {weighting!r}; choose one of {list(WEIGHTINGS)}")
    if not 0.0 <= drop_fraction < 1.0:
        raise BcoError(f"drop fraction must be in [0, 1), got {drop_fraction}")
    if weighting == "none":
        return None
    if weighting == "confidence":
        return np.asarray(inferred.confidence, dtype=np.float64)
    uncertainty = inferred.uncertainty()
    if np.ptp(uncertainty) == 0:
        raise BcoError(
            "the inverse model is equally unsure of every transition (the paper's fixed std), so "
            "`drop` has nothing to rank by: fit it with --std-head input or --ensemble 2 or more"
        )
    weights = np.ones(len(uncertainty))
    most = np.argsort(-uncertainty, kind="stable")[: round(drop_fraction * len(uncertainty))]
    weights[most] = 0.0
    return weights


def behavioral_clone(
    env: EnvInfo,
    states: np.ndarray,
    actions: np.ndarray,
    *,
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: EpochFn | None = None,
    init: Model | None = None,
    weights: np.ndarray | None = None,
) -> tuple[Model, dict[str, Any]]:
    """Fit the policy on full states and (inferred or, for the BC baseline, true) actions.

    An ensemble (`arch.ensemble` > 1) clones each member alike from its own seed; they act by
    their mean action. `init` continues training an existing policy, member by member
    (BCO(alpha)'s "improve the policy"); `weights` weight each transition (`sample_weights`).
    Returns the policy and its metrics.
    """
    from bco.training import fit_members  # torch: imported only by the commands that train

    model, metrics = fit_members(
        states,
        actions,
        role=ROLE_POLICY,
        env=env,
        input_kind=INPUT_STATE,
        input_indices=tuple(range(env.obs_dim)),
        arch=arch,
        config=config,
        seed=seed,
        data_sha256=data_sha256,
        progress=progress,
        init=init,
        weights=weights,
    )
    if weights is not None:
        metrics["weighted_samples"] = float(np.sum(weights > 0))
    return model, {**metrics, "samples": len(states)}
