"""A sweep's runs: merged with the rows of earlier sweeps, and summarised over seeds (mean with
a 95% bootstrap interval, standard error, the per-seed values of each method, demo count and
alpha, and the uncertainty's rank correlation across seeds). `bco sweep` writes the summary; the
report reads it from here."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from bco.methods import EVALUATED

CONFIDENCE = 0.95
RESAMPLES = 10_000
SPEARMAN = "inference_uncertainty_error_spearman"
WEAK_SPEARMAN = 0.3
"""A rank correlation of uncertainty with error below this counts as weak in the summary."""


def bootstrap_interval(
    values: list[float], statistic: Callable[[np.ndarray], Any] = np.mean
) -> tuple[float, float]:
    """The 95% percentile-bootstrap interval of `statistic` over seeds (fixed resampling seed,
    so a report is reproducible). For one task this is what rliable's stratified bootstrap
    computes; rliable itself is not a dependency for these few lines (it pulls arch and scipy)."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) < 2:
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(0)
    samples = statistic(x[rng.integers(0, len(x), size=(RESAMPLES, len(x)))], axis=1)
    tail = 100 * (1 - CONFIDENCE) / 2
    low, high = np.percentile(samples, [tail, 100 - tail])
    return float(low), float(high)


def _spread(values: list[float]) -> dict[str, Any]:
    """Median over seeds with its 95% interval, and how many seeds are weak."""
    low, high = bootstrap_interval(values, np.median)
    return {
        "median": float(np.median(values)),
        "ci_low": low,
        "ci_high": high,
        "seeds": len(values),
        "below_0.3": sum(v < WEAK_SPEARMAN for v in values),
    }


ORDER = [*EVALUATED, "bco_alpha"]


def group_key(run: dict[str, Any]) -> tuple[str, int, float | None]:
    alpha = run.get("alpha")
    return run["method"], int(run["demos"]), None if alpha is None else float(alpha)


def aggregate_sweep(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean with its 95% interval and standard error over seeds of each (method, demo count,
    alpha) in `runs`; where the runs have them, the uncertainty's rank correlation across seeds
    and the mean post-demonstration interactions."""
    groups: dict[tuple[str, int, float | None], list[dict[str, Any]]] = {}
    for r in runs:
        if r.get("normalized_score") is not None:
            groups.setdefault(group_key(r), []).append(r)
    order = {name: i for i, name in enumerate(ORDER)}

    def rank(key: tuple[str, int, float | None]) -> tuple[int, str, int, float]:
        method, demos, alpha = key
        return order.get(method, len(order)), method, demos, alpha or 0.0

    rows = []
    for key in sorted(groups, key=rank):
        group = sorted(groups[key], key=lambda r: int(r["seed"]))
        scores = [float(r["normalized_score"]) for r in group]
        n = len(scores)
        mean = sum(scores) / n
        var = sum((x - mean) ** 2 for x in scores) / (n - 1) if n > 1 else 0.0
        low, high = bootstrap_interval(scores)
        method, demos, alpha = key
        row = {
            "method": method,
            "demos": demos,
            "alpha": alpha,
            "seeds": n,
            "mean": mean,
            "ci_low": low,
            "ci_high": high,
            "stderr": math.sqrt(var / n),
            "seed_values": [int(r["seed"]) for r in group],
            "scores": scores,
        }
        spearman = [float(r[SPEARMAN]) for r in group if r.get(SPEARMAN) is not None]
        if spearman:
            row["uncertainty_error_spearman"] = _spread(spearman)
        post = [int(r.get("post_demo_interactions", 0)) for r in group]
        if any(post):
            row["mean_post_demo_interactions"] = float(np.mean(post))
        rows.append(row)
    return rows


def merge_runs(earlier: list[dict[str, Any]], rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """`rows`, plus the `earlier` rows of methods they do not include (sweeps of other
    methods), sorted by method, demo count, alpha and seed."""
    methods = {r["method"] for r in rows}
    kept = [r for r in earlier if r["method"] not in methods]

    def order(r: dict[str, Any]) -> tuple[str, int, float, int]:
        method, demos, alpha = group_key(r)
        return method, demos, -1.0 if alpha is None else alpha, int(r["seed"])

    return sorted([*kept, *rows], key=order)
