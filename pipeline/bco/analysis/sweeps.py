"""A sweep's runs: merged with the rows of earlier sweeps, and summarised over seeds (mean,
standard error and the per-seed values of each method, demo count and alpha). `bco sweep` writes
the summary; the report reads it from here."""

from __future__ import annotations

import math
from typing import Any

from bco.methods import EVALUATED

ORDER = [*EVALUATED, "bco_alpha"]


def group_key(run: dict[str, Any]) -> tuple[str, int, float | None]:
    alpha = run.get("alpha")
    return run["method"], int(run["demos"]), None if alpha is None else float(alpha)


def aggregate_sweep(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean and standard error over seeds of each (method, demo count, alpha) in `runs`."""
    groups: dict[tuple[str, int, float | None], list[tuple[int, float]]] = {}
    for r in runs:
        if r.get("normalized_score") is None:
            continue
        groups.setdefault(group_key(r), []).append((int(r["seed"]), float(r["normalized_score"])))
    order = {name: i for i, name in enumerate(ORDER)}
    rows = []
    for (method, demos, alpha), pairs in sorted(
        groups.items(), key=lambda kv: (order.get(kv[0][0], len(order)), kv[0][0], kv[0][1],
                                        kv[0][2] or 0.0)
    ):  # fmt: skip
        pairs.sort()
        scores = [score for _, score in pairs]
        n = len(scores)
        mean = sum(scores) / n
        var = sum((x - mean) ** 2 for x in scores) / (n - 1) if n > 1 else 0.0
        rows.append({"method": method, "demos": demos, "alpha": alpha, "seeds": n, "mean": mean,
                     "stderr": math.sqrt(var / n), "seed_values": [s for s, _ in pairs],
                     "scores": scores})  # fmt: skip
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
