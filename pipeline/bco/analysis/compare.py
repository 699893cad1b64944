"""A run's scores against the committed seed sweep: per domain and method, whether the run lies
within the spread of the sweep's seeds. Trained models differ in the last float digits across
CPUs, and RL amplifies that, so a rerun elsewhere is judged by the distribution, not by equality."""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Any

from bco import methods
from bco.analysis.report import DomainResults
from bco.analysis.tables import terminal_table

WITHIN, BELOW, ABOVE = "within", "below all seeds", "above all seeds"
TOOL, STUDY = "tool", "study"
"""Which pipeline produced a run's score: the tool's (`dvc repro`: BCO(0), BC, BCO(alpha)) or
the paper's study (`dvc repro -P`: the adversarial baselines)."""


@dataclass(frozen=True)
class Comparison:
    """One method's score in a run beside the sweep's seeds at the same demo count."""

    domain: str
    method: str
    demos: int | None
    run: float
    seeds: int
    seed_min: float
    seed_max: float
    seed_mean: float
    seed_sd: float
    verdict: str
    pipeline: str = TOOL

    @property
    def sds_from_mean(self) -> float | None:
        """How many of the seeds' standard deviations the run lies from their mean."""
        return (self.run - self.seed_mean) / self.seed_sd if self.seed_sd > 0 else None


def _verdict(run: float, scores: list[float]) -> str:
    if run < min(scores):
        return BELOW
    if run > max(scores):
        return ABOVE
    return WITHIN


def compare_with_sweeps(results: dict[str, DomainResults]) -> list[Comparison]:
    """Every method of each domain that the sweep covers at the run's demo count (BCO(alpha)
    at the run's alpha), in the report's order."""
    out = []
    for r in results.values():
        runs: list[tuple[str, str, int | None, float | None, float]] = [
            (name, methods.label(name), m.demo_episodes, None, m.normalized_score)
            for name, m in r.methods.items()
        ]
        if r.tool_bco_alpha is not None:
            run = r.tool_bco_alpha
            alpha = float(run["alpha"])
            label = f"BCO(alpha={alpha:g})"
            runs.append(
                ("bco_alpha", label, int(run["demo_episodes"]), alpha, run["normalized_score"])
            )
        for name, label, demos, alpha, score in runs:
            row = r.swept(name, demos, alpha)
            if row is None:
                continue
            if r.reference != "expert":  # a share of the demonstrator, not the paper's score
                label = f"{label} vs {r.reference}"
            scores = [float(s) for s in row["scores"]]
            out.append(
                Comparison(
                    domain=r.domain,
                    method=label,
                    demos=demos,
                    run=float(score),
                    seeds=len(scores),
                    seed_min=min(scores),
                    seed_max=max(scores),
                    seed_mean=statistics.fmean(scores),
                    seed_sd=statistics.stdev(scores) if len(scores) > 1 else 0.0,
                    verdict=_verdict(float(score), scores),
                    pipeline=STUDY if name in methods.ADVERSARIAL else TOOL,
                )
            )
    return out


def comparison_table(rows: list[Comparison], title: str) -> Any:
    """The comparison as a rich table (the command prints it)."""
    columns = ("domain", "method", "demos", "run", "seeds", "seed range", "s.d.", "verdict")
    numbers = ("demos", "run", "seeds", "seed range", "s.d.")
    cells = []
    for c in rows:
        away = "-" if c.sds_from_mean is None else f"{c.sds_from_mean:+.1f}"
        range_ = f"{c.seed_min:.3f}-{c.seed_max:.3f}"
        cells.append(
            (
                c.domain,
                c.method,
                str(c.demos),
                f"{c.run:.3f}",
                str(c.seeds),
                range_,
                away,
                c.verdict,
            )
        )
    return terminal_table(title, columns, cells, numbers, whole=("domain", "method"))
