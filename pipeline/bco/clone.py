"""Stage `behavioral-clone`: the imitation policy pi(a | s) by maximum likelihood."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.envs import EnvInfo
from bco.models import INPUT_STATE, Architecture, Model, TrainConfig
from bco.training import fit_model


def behavioral_clone(
    env: EnvInfo,
    states: np.ndarray,
    actions: np.ndarray,
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: Any = None,
    init: Model | None = None,
) -> tuple[Model, dict[str, Any]]:
    """Fit the policy on full states and (inferred or, for the BC baseline, true) actions.

    `init` continues training an existing policy (BCO(alpha)'s "improve the policy").
    """
    model, metrics = fit_model(
        "policy", env, INPUT_STATE, tuple(range(env.obs_dim)), states, actions,
        arch, config, seed, data_sha256, progress, init,
    )  # fmt: skip
    return model, {**metrics, "samples": len(states)}
