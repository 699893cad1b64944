"""Reading finished runs' metrics: for the report, every domain folder's metrics files, its
BCO(alpha) runs and its seed sweep, as plain data (`DomainMetrics`); for BCO(alpha), one
evaluation's metrics file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bco import layout
from bco.io.files import read_json
from bco.io.schemas import EvaluationMetrics, validated
from bco.methods import BCO0
from bco.types import DomainMetrics, Evaluation


def read_evaluation(path: Path | str) -> tuple[Evaluation, str]:
    """An evaluation's metrics file: the evaluation, and the sha256 of the policy it played."""
    what = "evaluation metrics"
    m = validated(EvaluationMetrics, read_json(path, what), path, what)
    fields = {k: getattr(m, k) for k in Evaluation.__dataclass_fields__}
    return Evaluation(**fields), m.policy_sha256


def read_metrics_tree(data: Path, sweeps: Path | None = None) -> dict[str, DomainMetrics]:
    """Every domain folder under `data` with a BCO(0) evaluation, or with BCO(alpha) runs; the
    seed sweeps from `sweeps` (default data/sweeps)."""
    sweeps = sweeps if sweeps is not None else data / "sweeps"
    out: dict[str, DomainMetrics] = {}
    if not data.is_dir():
        return out
    for folder in sorted(p for p in data.iterdir() if (p / layout.METRICS).is_dir()):
        metrics = folder / layout.METRICS
        alpha = [
            read_json(path, "metrics")
            for path in sorted(metrics.glob("bco_alpha/*.json"))
            if not path.name.endswith(".iterations.json")
        ]
        if not (metrics / BCO0.evaluation_metrics).is_file() and not alpha:
            continue
        files = {
            p.name: read_json(p, "metrics")
            for p in sorted(metrics.glob("*.json"))
            if not p.name.endswith(".iterations.json")  # the tool's BCO(alpha) run's rows
        }
        out[folder.name] = DomainMetrics(
            domain=folder.name,
            files=files,
            bco_alpha=alpha,
            sweep_runs=read_sweep(sweeps / f"{folder.name}.json"),
        )
    return out


def read_sweep(path: Path) -> list[dict[str, Any]]:
    """The runs of a sweep file (data/sweeps/<domain>.json), none if there is no file."""
    if not path.is_file():
        return []
    return list(read_json(path, "sweep").get("runs", []))
