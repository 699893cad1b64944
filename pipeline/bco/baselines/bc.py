"""Baselines the paper compares BCO with. BC: the same policy class as BCO's, cloned from the
demonstrator's true actions (the withheld file), with no environment interaction at all."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.errors import BcoError
from bco.models import Architecture, Model, TrainConfig
from bco.stages.clone import behavioral_clone
from bco.types import DemoActions, Demos, EpochFn


def true_action_pairs(demos: Demos, true: DemoActions) -> tuple[np.ndarray, np.ndarray]:
    """(state, true action) for every demo transition, matched on (episode, frame)."""
    if demos.env.env_id != true.env.env_id:
        raise BcoError(f"demos are for {demos.env.env_id}, true actions for {true.env.env_id}")
    rows_t, _ = demos.transition_rows()
    actions = true.at(demos.episode_index[rows_t], demos.frame_index[rows_t], "demo transition")
    return demos.obs[rows_t], actions


def behavioral_cloning_baseline(
    demos: Demos,
    true: DemoActions,
    *,
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: EpochFn | None = None,
) -> tuple[Model, dict[str, Any]]:
    """BC on the true actions; its metrics carry its interaction counts (none)."""
    states, actions = true_action_pairs(demos, true)
    model, metrics = behavioral_clone(
        demos.env,
        states,
        actions,
        arch=arch,
        config=config,
        seed=seed,
        data_sha256=data_sha256,
        progress=progress,
    )
    model.info["baseline"] = "bc"
    metrics.update(
        baseline="bc",
        demo_episodes=demos.n_episodes,
        pre_demo_interactions=0,
        post_demo_interactions=0,
    )
    return model, metrics
