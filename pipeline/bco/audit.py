"""Scoring inferred actions against the withheld true ones. An audit, not a BCO stage: it is the
only reader of the withheld-actions file besides the BC baseline."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.artifacts import DemoActions, InferredActions
from bco.errors import BcoError


def score_inferred_actions(inferred: InferredActions, true: DemoActions) -> dict[str, Any]:
    """Accuracy (discrete) or error per dimension (continuous) of the inferred demo actions."""
    if inferred.env.env_id != true.env.env_id:
        raise BcoError(
            f"inferred actions are for {inferred.env.env_id}, true actions for {true.env.env_id}"
        )
    key = {
        (int(e), int(f)): i
        for i, (e, f) in enumerate(zip(true.episode_index, true.frame_index, strict=True))
    }
    try:
        rows = np.array(
            [
                key[(int(e), int(f))]
                for e, f in zip(inferred.episode_index, inferred.frame_index, strict=True)
            ]
        )
    except KeyError as exc:
        raise BcoError(f"inferred transition (episode, frame) {exc} has no true action") from None
    truth = true.actions[rows]
    out: dict[str, Any] = {
        "transitions": len(rows),
        "bco_iteration": inferred.bco_iteration,
        "model_sha256": inferred.model_sha256,
        "mean_confidence": float(inferred.confidence.mean()),
    }
    if inferred.env.action_space.is_discrete:
        correct = inferred.actions == truth
        n = inferred.env.action_space.n
        confusion = np.zeros((n, n), dtype=int)
        np.add.at(confusion, (truth, inferred.actions), 1)
        out.update(
            accuracy=float(correct.mean()),
            confusion_true_by_inferred=confusion.tolist(),
            mean_confidence_correct=float(inferred.confidence[correct].mean())
            if correct.any()
            else None,
            mean_confidence_wrong=float(inferred.confidence[~correct].mean())
            if (~correct).any()
            else None,
        )
    else:
        err = inferred.actions - truth
        out.update(
            mae_per_dim=np.abs(err).mean(axis=0).tolist(),
            rmse_per_dim=np.sqrt((err**2).mean(axis=0)).tolist(),
            mae=float(np.abs(err).mean()),
        )
    return out
