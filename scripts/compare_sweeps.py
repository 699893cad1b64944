"""Compare a variant's seed sweep with a baseline's, seed by seed (markdown table rows).

For each method and demo count both sweeps hold: the variant's mean normalized score with its
95% bootstrap interval and worst seed, the paired difference (mean over the seeds both ran, with
its standard error) and how many seeds it is better on; where inference was scored, the mean
inference MAE (continuous) or accuracy (discrete) and the uncertainty-error Spearman (median,
seeds below 0.3, minimum; over the seeds where it is defined) of each.
Example:
    python scripts/compare_sweeps.py data/sweeps/reacher.json reports/ensemble/defaults/reacher.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bco.analysis.sweeps import SPEARMAN, WEAK_SPEARMAN, bootstrap_interval, group_key


def _by_seed(path: Path) -> dict[tuple[str, int, float | None], dict[int, dict[str, Any]]]:
    runs: dict[tuple[str, int, float | None], dict[int, dict[str, Any]]] = {}
    for run in json.loads(path.read_text())["runs"]:
        runs.setdefault(group_key(run), {})[int(run["seed"])] = run
    return runs


def _score(runs: dict[int, dict[str, Any]]) -> str:
    scores = [r["normalized_score"] for r in runs.values()]
    low, high = bootstrap_interval(scores)
    return f"{np.mean(scores):.3f} [{low:.3f}, {high:.3f}], worst {min(scores):.3f}"


def _inference(runs: dict[int, dict[str, Any]]) -> str:
    if not all(SPEARMAN in r for r in runs.values()):
        return ""
    kind = "mae" if all("inference_mae" in r for r in runs.values()) else "accuracy"
    parts = [f"{kind} {np.mean([r[f'inference_{kind}'] for r in runs.values()]):.4f}"]
    rho = [r[SPEARMAN] for r in runs.values() if r[SPEARMAN] is not None]
    if rho:
        weak = sum(v < WEAK_SPEARMAN for v in rho)
        parts.append(f"Spearman {np.median(rho):.3f}, {weak} below 0.3, min {min(rho):.3f}")
    return ", ".join(parts)


def _label(key: tuple[str, int, float | None]) -> str:
    method, _, alpha = key
    return method if alpha is None else f"{method} {alpha:g}"


def compare(baseline: Path, variant: Path) -> list[str]:
    """One markdown row per (method, demos, alpha) both sweeps ran."""
    base, new = _by_seed(baseline), _by_seed(variant)
    columns = ["method", "demos", "seeds", "baseline", "variant", "paired, better"]
    columns.append("inference: baseline; variant")
    rows = ["| " + " | ".join(columns) + " |", "|---" * len(columns) + "|"]
    for key in sorted(base.keys() & new.keys(), key=lambda k: (k[0], k[1], k[2] or 0.0)):
        seeds = sorted(base[key].keys() & new[key].keys())
        diff = [new[key][s]["normalized_score"] - base[key][s]["normalized_score"] for s in seeds]
        se = float(np.std(diff, ddof=1) / math.sqrt(len(diff))) if len(diff) > 1 else math.nan
        better = sum(d > 0 for d in diff)
        inference = "; ".join(filter(None, (_inference(base[key]), _inference(new[key]))))
        rows.append(
            f"| {_label(key)} | {key[1]} | {len(seeds)} | {_score(base[key])} | {_score(new[key])} "
            f"| {np.mean(diff):+.4f} +/- {se:.4f}, {better} of {len(seeds)} | {inference} |"
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", type=Path)
    parser.add_argument("variant", type=Path)
    args = parser.parse_args(argv)
    print("\n".join(compare(args.baseline, args.variant)))


if __name__ == "__main__":
    sys.exit(main())
