"""Stage `fit-inverse-model`: the agent-specific inverse dynamics model M(a | s^a_t, s^a_t+1)."""

from __future__ import annotations

from typing import Any

from bco.artifacts import Transitions
from bco.models import INPUT_TRANSITION, Architecture, Model, TrainConfig, transition_features
from bco.training import fit_model


def fit_inverse_model(
    transitions: Transitions,
    agent_indices: tuple[int, ...],
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: Any = None,
    init: Model | None = None,
) -> tuple[Model, dict[str, Any]]:
    """Maximum likelihood on the agent-specific part of the states only (task features unseen).

    `init` continues training an existing inverse model on (more) data instead of starting anew.
    """
    idx = list(agent_indices)
    x = transition_features(transitions.obs, transitions.next_obs, idx)
    model, metrics = fit_model(
        "inverse_model", transitions.env, INPUT_TRANSITION, tuple(idx), x, transitions.actions,
        arch, config, seed, data_sha256, progress, init,
    )  # fmt: skip
    return model, {**metrics, "agent_indices": idx, "transitions": len(transitions)}
