"""Stage `fit-inverse-model`: the agent-specific inverse dynamics model M(a | s^a_t, s^a_t+1)."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.errors import BcoError
from bco.models import (
    FORM_FORWARD,
    INPUT_TRANSITION,
    PRIOR_DEMOS,
    ROLE_INVERSE_MODEL,
    Architecture,
    Model,
    TrainConfig,
    transition_features,
)
from bco.types import EpochFn, Transitions


def fit_inverse_model(
    transitions: Transitions,
    agent_indices: tuple[int, ...],
    *,
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: EpochFn | None = None,
    init: Model | None = None,
    features: np.ndarray | None = None,
) -> tuple[Model, dict[str, Any]]:
    """Maximum likelihood on the agent-specific part of the states only (task features unseen).

    `init` continues training an existing inverse model on (more) data instead of starting anew.
    An ensemble (`arch.ensemble` > 1) trains each member alike, from its own seed
    (seeds.ensemble_member_seed: member 0 is the single model), each continuing its own member
    of `init`. Returns the model and its training metrics (member 0's, and every member's
    validation loss).

    `features`: the transitions' model inputs (`transition_features` at `agent_indices`) where
    the caller keeps them already: BCO(alpha) extends them by each iteration's transitions
    instead of building them again from every transition.
    """
    if arch.form == FORM_FORWARD and not transitions.env.action_space.is_discrete:
        raise BcoError(
            f"inverse_model.form forward labels discrete actions; {transitions.env.env_id}'s "
            "are continuous (use form direct)"
        )
    if arch.prior == PRIOR_DEMOS and not transitions.env.action_space.is_discrete:
        raise BcoError(
            f"inverse_model.prior demos fits the demonstrator's action frequencies; "
            f"{transitions.env.env_id}'s actions are continuous (use prior uniform)"
        )
    if arch.prior == PRIOR_DEMOS and arch.form != FORM_FORWARD:
        raise BcoError(
            "inverse_model.prior demos needs form forward: it fits the scale of a forward "
            "model's likelihoods with the prior (a classifier's probabilities have none)"
        )
    if arch.prior == PRIOR_DEMOS and arch.ensemble > 1:
        raise BcoError(
            f"inverse_model.prior demos fits one forward model's likelihoods; ensemble "
            f"{arch.ensemble} mixes several (use ensemble 1)"
        )
    idx = list(agent_indices)
    if features is None:
        x = transition_features(transitions.obs, transitions.next_obs, idx)
    elif features.shape != (len(transitions), 2 * len(idx)):
        raise BcoError(
            f"inverse-model inputs of shape {features.shape} for {len(transitions)} transitions "
            f"of {len(idx)} agent features"
        )
    else:
        x = features
    from bco.training import fit_members  # torch: imported only by the commands that train

    model, metrics = fit_members(
        x,
        transitions.actions,
        role=ROLE_INVERSE_MODEL,
        env=transitions.env,
        input_kind=INPUT_TRANSITION,
        input_indices=tuple(idx),
        arch=arch,
        config=config,
        seed=seed,
        data_sha256=data_sha256,
        progress=progress,
        init=init,
    )
    return model, {**metrics, "agent_indices": idx, "transitions": len(transitions)}
