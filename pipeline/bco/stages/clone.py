"""Stage `behavioral-clone`: the imitation policy pi(a | s) by maximum likelihood."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.envs import EnvInfo
from bco.models import INPUT_STATE, ROLE_POLICY, Architecture, Model, TrainConfig
from bco.types import EpochFn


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
) -> tuple[Model, dict[str, Any]]:
    """Fit the policy on full states and (inferred or, for the BC baseline, true) actions.

    `init` continues training an existing policy (BCO(alpha)'s "improve the policy").
    Returns the policy and its training metrics.
    """
    from bco.training import fit_model  # torch: imported only by the commands that train

    model, metrics = fit_model(
        states, actions, role=ROLE_POLICY, env=env, input_kind=INPUT_STATE,
        input_indices=tuple(range(env.obs_dim)), arch=arch, config=config, seed=seed,
        data_sha256=data_sha256, progress=progress, init=init,
    )  # fmt: skip
    return model, {**metrics, "samples": len(states)}
