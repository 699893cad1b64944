"""Stage `behavioral-clone`: the imitation policy pi(a | s) by maximum likelihood."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.envs import EnvInfo
from bco.models import INPUT_STATE, Architecture, Model, TrainConfig
from bco.training import library_versions, train_max_likelihood


def behavioral_clone(
    env: EnvInfo,
    states: np.ndarray,
    actions: np.ndarray,
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: Any = None,
) -> tuple[Model, dict[str, Any]]:
    """Fit the policy on full states and (inferred or, for the BC baseline, true) actions."""
    result = train_max_likelihood(states, actions, env.action_space, arch, config, seed, progress)
    metrics = {
        **result.metrics,
        "architecture": arch.describe(),
        "samples": len(states),
        "seed": seed,
    }
    model = Model(
        role="policy",
        env=env,
        architecture=arch,
        input_kind=INPUT_STATE,
        input_indices=tuple(range(env.obs_dim)),
        input_mean=result.input_mean,
        input_std=result.input_std,
        layers=result.layers,
        log_std=result.log_std,
        info={
            "training_data_sha256": data_sha256,
            "training": dict(config.__dict__),
            "metrics": result.metrics,
            **library_versions(),
        },
    )
    return model, metrics
