"""A sweep's files: each finished cell's row (data/sweeps/cells/<domain>/<key>.json, what makes a
sweep resumable), the per-domain files the report reads (data/sweeps/<domain>.json), the inputs
every cell of a domain reads, and the code version that keys the cells."""

from __future__ import annotations

import hashlib
import importlib.metadata
from pathlib import Path
from typing import Any

import bco
from bco import layout
from bco.io.experts import read_reference
from bco.io.files import file_sha256, read_json, require_file, write_json
from bco.io.tables import read_demo_actions, read_demos
from bco.sweeps.aggregate import aggregate_sweep, group_key
from bco.sweeps.cells import DomainInputs
from bco.sweeps.grid import CellPlan, digest

CELLS = "cells"

# Modules that present, store or schedule results but do not change a cell's numbers: editing
# them keeps finished cells valid. Everything else in the package is part of the code version.
# (config.py and sweeps/grid.py shape the settings, which are in the key themselves.)
_NOT_COMPUTING = ("cli/", "io/", "analysis/report.py", "analysis/plots.py", "pipelines.py",
                  "config.py", "errors.py", "layout.py", "limits.py", "methods.py",
                  "sweeps/__init__.py", "sweeps/driver.py", "sweeps/aggregate.py",
                  "sweeps/grid.py")  # fmt: skip
_PACKAGES = ("torch", "numpy", "gymnasium", "mujoco", "stable-baselines3", "sb3-contrib")


def code_version() -> str:
    """Digest of the package source that computes results, and of the numerical packages."""
    root = Path(bco.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if not rel.startswith(_NOT_COMPUTING):
            h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    versions = {p: importlib.metadata.version(p) for p in _PACKAGES}
    return digest({"source": h.hexdigest(), "packages": versions})


def _domain_files(data: Path, domain: str) -> tuple[Path, Path, Path]:
    folder = data / domain
    return (
        folder / layout.DEMOS,
        folder / layout.WITHHELD_ACTIONS,
        layout.expert_folder(domain, data) / layout.EXPERT_SUMMARY,
    )


def read_domain_inputs(data: Path, domain: str) -> tuple[DomainInputs, str]:
    """A domain's demos, withheld actions and expert summary, and the digest of the three files."""
    demos, withheld, summary = _domain_files(data, domain)
    hint = f"run `dvc repro demos@{domain}` first"
    for path in (demos, withheld):
        require_file(path, f"demos file ({hint})")
    inputs = DomainInputs(read_demos(demos), read_demo_actions(withheld), read_reference(summary))
    return inputs, digest([file_sha256(p) for p in (demos, withheld, summary)])


class CellStore:
    """Finished cells, one JSON file each, written atomically as each cell finishes."""

    def __init__(self, sweeps: Path) -> None:
        self.folder = sweeps / CELLS

    def path(self, plan: CellPlan) -> Path:
        return self.folder / plan.cell.domain / f"{plan.key}.json"

    def finished(self, plans: list[CellPlan]) -> dict[str, dict[str, Any]]:
        """The rows of the cells in `plans` that have finished, by key."""
        out = {}
        for plan in plans:
            path = self.path(plan)
            if path.is_file():
                out[plan.key] = read_json(path, "sweep cell")["row"]
        return out

    def save(self, plan: CellPlan, row: dict[str, Any]) -> None:
        write_json(self.path(plan), {"row": row, "settings": plan.settings})


def write_domain_sweep(sweeps: Path, domain: str, rows: list[dict[str, Any]]) -> Path:
    """data/sweeps/<domain>.json: `rows`, plus the rows already there of methods they do not
    include (earlier sweeps of other methods), and their summary over seeds."""
    path = sweeps / f"{domain}.json"
    methods = {r["method"] for r in rows}
    kept = []
    if path.is_file():
        kept = [r for r in read_json(path, "sweep").get("runs", []) if r["method"] not in methods]
    runs = sorted([*kept, *rows], key=lambda r: (*_sortable(group_key(r)), int(r["seed"])))
    write_json(path, {"domain": domain, "runs": runs, "summary": aggregate_sweep(runs)})
    return path


def _sortable(key: tuple[str, int, float | None]) -> tuple[str, int, float]:
    method, demos, alpha = key
    return method, demos, -1.0 if alpha is None else alpha
