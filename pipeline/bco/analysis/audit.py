"""Scoring inferred actions against the withheld true ones. An audit, not a BCO stage: it is the
only reader of the withheld-actions file besides the BC baseline."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.analysis.tables import terminal_table
from bco.errors import BcoError
from bco.types import DemoActions, InferredActions


def score_inferred_actions(inferred: InferredActions, true: DemoActions) -> dict[str, Any]:
    """Accuracy (discrete) or error per dimension (continuous) of the inferred demo actions."""
    if inferred.env.env_id != true.env.env_id:
        raise BcoError(
            f"inferred actions are for {inferred.env.env_id}, true actions for {true.env.env_id}"
        )
    truth = _aligned_truth(inferred, true)
    out: dict[str, Any] = {
        "transitions": len(truth),
        "bco_iteration": inferred.bco_iteration,
        "model_sha256": inferred.model_sha256,
        "mean_confidence": float(inferred.confidence.mean()),
    }
    out.update(uncertainty_scores(inferred, truth))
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


LEAST_CERTAIN = 0.1
"""The share of transitions the uncertainty report singles out as least certain."""


def row_errors(inferred: InferredActions, truth: np.ndarray) -> np.ndarray:
    """Per transition: 1 where a discrete label is wrong, else 0; or the mean absolute error
    over the action's dimensions (continuous)."""
    if inferred.env.action_space.is_discrete:
        return (inferred.actions != truth).astype(np.float64)
    return np.abs(inferred.actions - truth).mean(axis=1).astype(np.float64)


def uncertainty_scores(inferred: InferredActions, truth: np.ndarray) -> dict[str, Any]:
    """How well the audit's uncertainty (`InferredActions.uncertainty`) predicts the actual error:
    Spearman's
    rank correlation, and the error of the least certain 10% against the rest (for discrete
    actions also the share of the wrong labels that lie in those 10%)."""
    error = row_errors(inferred, truth)
    uncertainty = inferred.uncertainty()
    if np.ptp(uncertainty) == 0:  # the paper's fixed std: no transition is less certain
        return {
            "uncertainty_error_spearman": None,
            "least_certain_share": LEAST_CERTAIN,
            "least_certain_error": None,
            "rest_error": None,
        }
    n_least = max(1, round(LEAST_CERTAIN * len(error)))
    # stable order: ties keep file order, so the report does not depend on the sort algorithm
    order = np.argsort(-uncertainty, kind="stable")
    least, rest = error[order[:n_least]], error[order[n_least:]]
    out: dict[str, Any] = {
        "uncertainty_error_spearman": spearman(uncertainty, error),
        "least_certain_share": LEAST_CERTAIN,
        "least_certain_error": float(least.mean()),
        "rest_error": float(rest.mean()) if len(rest) else None,
    }
    if inferred.env.action_space.is_discrete:
        wrong = error.sum()
        out["least_certain_wrong_share"] = float(least.sum() / wrong) if wrong else None
    return out


def spearman(x: np.ndarray, y: np.ndarray) -> float | None:
    """Spearman's rank correlation (ties take their average rank); None where either side is
    constant. Written here because numpy has no rank correlation and scipy is not a dependency."""
    rx, ry = _ranks(x), _ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return None
    return float(np.corrcoef(rx, ry)[0, 1])


def _ranks(values: np.ndarray) -> np.ndarray:
    _, inverse, counts = np.unique(values, return_inverse=True, return_counts=True)
    ends = np.cumsum(counts)
    average = ends - (counts - 1) / 2.0  # 1-based average rank of each distinct value
    return average[inverse]


def audit_inferred_actions(
    inferred: InferredActions, true: DemoActions | None = None, least: int = 10
) -> dict[str, Any]:
    """Everything `bco audit` reports about one audit file (any BCO(alpha) iteration).

    Confidence distribution, the least confident transitions, a per-episode summary and, when the
    withheld true actions are given, accuracy (discrete) or error per dimension (continuous),
    overall and per episode.
    """
    conf = np.asarray(inferred.confidence, dtype=np.float64)
    counts, edges = np.histogram(conf, bins=10, range=(0.0, 1.0))
    truth = _aligned_truth(inferred, true) if true is not None else None
    discrete = inferred.env.action_space.is_discrete
    if truth is None:
        per_row = None
    elif discrete:
        per_row = (inferred.actions == truth).astype(np.float64)  # 1 = correct
    else:
        per_row = np.abs(inferred.actions - truth).mean(axis=1)  # mean abs. error over dims

    order = np.argsort(conf, kind="stable")[:least]
    least_rows = []
    for i in order:
        row: dict[str, Any] = {
            "episode_index": int(inferred.episode_index[i]),
            "frame_index": int(inferred.frame_index[i]),
            "inferred_action": _plain(inferred.actions[i]),
            "confidence": float(conf[i]),
        }
        if truth is not None:
            row["true_action"] = _plain(truth[i])
        least_rows.append(row)

    episodes = []
    for e in dict.fromkeys(inferred.episode_index.tolist()):
        rows = inferred.episode_index == e
        summary: dict[str, Any] = {
            "episode_index": int(e),
            "transitions": int(rows.sum()),
            "mean_confidence": float(conf[rows].mean()),
            "min_confidence": float(conf[rows].min()),
        }
        if per_row is not None:
            summary["accuracy" if discrete else "mae"] = float(per_row[rows].mean())
        episodes.append(summary)

    report: dict[str, Any] = {
        "env_id": inferred.env.env_id,
        "transitions": len(conf),
        "bco_iteration": inferred.bco_iteration,
        "model_sha256": inferred.model_sha256,
        "confidence": {
            "mean": float(conf.mean()),
            "quantiles": {
                str(q): float(np.quantile(conf, q)) for q in (0.0, 0.05, 0.25, 0.5, 0.75, 1.0)
            },
            "histogram": {"edges": edges.tolist(), "counts": counts.tolist()},
        },
        "least_confident": least_rows,
        "episodes": episodes,
        "true_actions": true is not None,
    }
    if true is not None:
        report["score"] = score_inferred_actions(inferred, true)
        report["error_by_uncertainty"] = error_by_uncertainty(
            inferred, _aligned_truth(inferred, true)
        )
    return report


def error_by_uncertainty(
    inferred: InferredActions, truth: np.ndarray, bins: int = 10
) -> list[dict[str, Any]]:
    """The transitions in `bins` equal groups from most to least certain: each group's mean
    uncertainty and mean error (error rate, or mean absolute error)."""
    error = row_errors(inferred, truth)
    uncertainty = inferred.uncertainty()
    order = np.argsort(uncertainty, kind="stable")
    out = []
    for i, rows in enumerate(np.array_split(order, min(bins, len(order)))):
        out.append(
            {
                "group": i,
                "transitions": len(rows),
                "mean_uncertainty": float(uncertainty[rows].mean()),
                "mean_error": float(error[rows].mean()),
            }
        )
    return out


def _aligned_truth(inferred: InferredActions, true: DemoActions) -> np.ndarray:
    """The true action of each inferred row, matched on (episode, frame)."""
    return true.at(inferred.episode_index, inferred.frame_index, "inferred transition")


def _plain(action: Any) -> Any:
    value = np.asarray(action)
    return value.item() if value.ndim == 0 else [round(float(x), 6) for x in value]


def audit_tables(report: dict[str, Any], title: str) -> list[Any]:
    """The audit report as rich tables: summary, least confident transitions, per episode."""
    figures = ("transitions", "mean confidence", "5% quantile", "median")
    conf = report["confidence"]
    score = report.get("score", {})
    if "accuracy" in score:
        shown = f"accuracy {score['accuracy']:.1%}"
    elif "mae" in score:
        shown = "MAE per dim " + ", ".join(f"{v:.4f}" for v in score["mae_per_dim"])
    else:
        shown = "no true actions"
    quantiles = conf["quantiles"]
    overall = (str(report["transitions"]), f"{conf['mean']:.3f}", f"{quantiles['0.05']:.3f}",
               f"{quantiles['0.5']:.3f}", shown)  # fmt: skip
    summary = terminal_table(title, (*figures, "score"), [overall], figures)
    keys = ["episode_index", "frame_index", "inferred_action", "confidence"]
    keys += ["true_action"] if report["true_actions"] else []
    lows = terminal_table(
        f"{len(report['least_confident'])} least confident transitions",
        keys,
        [[f"{r[k]:.3f}" if k == "confidence" else str(r[k]) for k in keys]
         for r in report["least_confident"]],
        ("episode_index", "frame_index", "confidence"),
    )  # fmt: skip
    columns = list(report["episodes"][0]) if report["episodes"] else []
    rows = [[f"{v:.3f}" if isinstance(v, float) else str(v) for v in row.values()]
            for row in report["episodes"]]  # fmt: skip
    per_episode = terminal_table("per episode", columns, rows, columns)
    candidates = report.get("exploration_candidates")
    if not candidates:
        return [summary, lows, per_episode]
    return [summary, lows, per_episode, candidates_table(candidates, report["exploration_chosen"])]


def candidates_table(candidates: list[dict[str, Any]], chosen: list[str]) -> Any:
    """An auto exploration's candidates: each probe's steps, the mean distance of a demo
    transition to its nearest explored one (in the probes' spacing), the share within two
    spacings, the distance it was ranked by (a candidate correlated in time takes a margin:
    bco.stages.explore.CORRELATED_MARGIN; files before it ranked by the distance itself), and
    which the rest of the steps went to."""
    columns = ("candidate", "steps", "demo distance", "coverage", "ranked by", "chosen")
    rows = [
        (c["label"], str(c["steps"]), f"{c['demo_distance']:.3f}", f"{c['coverage']:.3f}",
         f"{c.get('rank_distance', c['demo_distance']):.3f}", "yes" if c["label"] in chosen else "")
        for c in candidates
    ]  # fmt: skip
    return terminal_table(
        "exploration candidates (strategy auto)", columns, rows, columns[1:5], ("candidate",)
    )
