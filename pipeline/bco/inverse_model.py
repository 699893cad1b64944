"""Stage `fit-inverse-model`: the agent-specific inverse dynamics model M(a | s^a_t, s^a_t+1)."""

from __future__ import annotations

from typing import Any

from bco.artifacts import Transitions
from bco.models import INPUT_TRANSITION, Architecture, Model, TrainConfig
from bco.models import transition_features as _features
from bco.training import library_versions, train_max_likelihood


def fit_inverse_model(
    transitions: Transitions,
    agent_indices: tuple[int, ...],
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: Any = None,
) -> tuple[Model, dict[str, Any]]:
    """Maximum likelihood on the agent-specific part of the states only (task features unseen)."""
    idx = list(agent_indices)
    x = _features(transitions.obs, transitions.next_obs, idx)
    result = train_max_likelihood(
        x, transitions.actions, transitions.env.action_space, arch, config, seed, progress
    )
    metrics = {
        **result.metrics,
        "architecture": arch.describe(),
        "agent_indices": idx,
        "transitions": len(transitions),
        "seed": seed,
    }
    model = Model(
        role="inverse_model",
        env=transitions.env,
        architecture=arch,
        input_kind=INPUT_TRANSITION,
        input_indices=tuple(idx),
        input_mean=result.input_mean,
        input_std=result.input_std,
        layers=result.layers,
        log_std=result.log_std,
        info={
            "training_data_sha256": data_sha256,
            "training": {k: v for k, v in config.__dict__.items()},
            "metrics": result.metrics,
            **library_versions(),
        },
    )
    return model, metrics
