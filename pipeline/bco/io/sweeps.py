"""A sweep's files: each finished cell's record (data/sweeps/cells/<domain>/<key>.json, what
makes a sweep resumable), the per-domain files the report reads (data/sweeps/<domain>.json), the
inputs every cell of a domain reads, and the code version that keys the cells."""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import bco
from bco import layout
from bco.io.experts import read_reference
from bco.io.files import file_sha256, read_json, require_file, write_json
from bco.io.tables import read_demo_actions, read_demos
from bco.types import DemoActions, Demos, ExpertReference

CELLS = "cells"

# Modules that present, store or schedule results but do not change a cell's numbers: editing
# them keeps finished cells valid. Everything else in the package is part of the code version.
# (settings.py, params_files.py, io/config.py and sweeps/grid.py shape the settings, which are
# in the key themselves: a cell's settings hold every value its run reads, so no default
# decides one.)
_NOT_COMPUTING = (
    "cli/",
    "io/",
    "analysis/report.py",
    "analysis/plots.py",
    "analysis/sweeps.py",
    "analysis/compare.py",
    "pipelines.py",
    "sources.py",
    "settings.py",
    "params_files.py",
    "analysis/tables.py",
    "flags.py",
    "errors.py",
    "layout.py",
    "methods.py",
    "sweeps/__init__.py",
    "sweeps/driver.py",
    "sweeps/grid.py",
)
# Of the cells, only GAIL, GAIfO and FEM import these (tests/test_sweep.py checks that the
# others do not; the experts' code reaches BCO cells only through the demos, whose files key
# them): they are in the adversarial cells' code version alone, so work on the generator or
# the adversarial loop does not invalidate every BCO and BC cell.
ADVERSARIAL_ONLY = (
    "baselines/adversarial.py",
    "baselines/generator.py",
    "baselines/rewards.py",
    "experts.py",
)
_PACKAGES = ("torch", "numpy", "gymnasium", "mujoco", "stable-baselines3", "sb3-contrib")


def code_version(adversarial: bool = False) -> str:
    """Digest of the package source that computes results (its syntax, see `_syntax`), and of
    the numerical packages; with `adversarial`, the version of GAIL, GAIfO and FEM cells (their
    own modules too)."""
    root = Path(bco.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith(ADVERSARIAL_ONLY) and not adversarial:
            continue
        if not rel.startswith(_NOT_COMPUTING):
            h.update(rel.encode() + b"\0" + _syntax(path.read_text()).encode() + b"\0")
    versions = {p: importlib.metadata.version(p) for p in _PACKAGES}
    record = {"packages": versions, "source": h.hexdigest()}
    return hashlib.sha256(
        json.dumps(record, sort_keys=True, separators=(",", ":")).encode()
    ).hexdigest()


def _syntax(source: str) -> str:
    """A module's syntax tree without its docstrings, as text: comments, docstrings and layout
    do not change a cell's numbers, so editing them keeps finished cells valid. Written out by
    hand, not by ast.dump, whose text lists fields that newer Pythons add empty."""

    def text(node: Any) -> str:
        if isinstance(node, list):
            return "[" + ",".join(text(n) for n in node if not _is_docstring(n)) + "]"
        if not isinstance(node, ast.AST):
            return repr(node)
        fields = ((k, getattr(node, k, None)) for k in node._fields)
        inner = ",".join(f"{k}={text(v)}" for k, v in fields if v is not None and v != [])
        return f"{type(node).__name__}({inner})"

    return text(ast.parse(source))


def _is_docstring(node: Any) -> bool:
    """A statement that is a bare string: a docstring, which does nothing when run."""
    return (
        isinstance(node, ast.Expr)
        and isinstance(node.value, ast.Constant)
        and isinstance(node.value.value, str)
    )


def read_domain_inputs(
    data: Path, domain: str
) -> tuple[Demos, DemoActions, ExpertReference, list[str]]:
    """A domain's demos, withheld actions and expert summary, and the sha256 of the three files."""
    folder = data / domain
    demos, withheld = folder / layout.DEMOS, folder / layout.WITHHELD_ACTIONS
    summary = layout.expert_folder(domain, data) / layout.EXPERT_SUMMARY
    for path in (demos, withheld):
        require_file(path, f"demos file (run `dvc repro demos@{domain}` first)")
    hashes = [file_sha256(p) for p in (demos, withheld, summary)]
    return read_demos(demos), read_demo_actions(withheld), read_reference(summary), hashes


ATTEMPTS = "attempts"


class CellStore:
    """Finished cells, one JSON file each, written atomically as each cell finishes."""

    def __init__(self, sweeps: Path, code: str = "") -> None:
        self.folder = sweeps / CELLS
        self.code = code

    def path(self, domain: str, key: str) -> Path:
        return self.folder / domain / f"{key}.json"

    def finished(self, cells: list[tuple[str, str]]) -> dict[str, dict[str, Any]]:
        """The rows of those (domain, key) cells that have finished, by key."""
        out = {}
        for domain, key in cells:
            path = self.path(domain, key)
            if path.is_file():
                out[key] = read_json(path, "sweep cell")["row"]
        return out

    def save(
        self, domain: str, key: str, row: dict[str, Any], settings: dict[str, Any], code: str = ""
    ) -> None:
        """Store a finished cell; `code` is the code version in its key (default the store's)."""
        record = {"row": row, "settings": settings, "code_version": code or self.code}
        write_json(self.path(domain, key), record)

    def stale(self, keys: set[str]) -> list[Path]:
        """Stored cells whose key is none of `keys` (another code version, settings or
        inputs, or a cell the grid no longer has): they can never be read again."""
        return sorted(p for p in self.folder.glob("*/*.json") if p.stem not in keys)

    def delete(self, paths: list[Path]) -> None:
        """Remove stored cells (`stale`'s, once the grid is complete)."""
        for path in paths:
            path.unlink()


@dataclass(frozen=True)
class Scratch:
    """Each running cell's scratch folder on its node, `<root>/<key>/`: one line per attempt
    (the process that ran it), removed when the cell finishes; a folder left behind is a cell
    whose worker died. Passed to the sweep driver's Ray tasks, which run it on their node."""

    root: str

    def start(self, key: str) -> int:
        """Record an attempt at the cell; how many there have been, this one included."""
        folder = Path(self.root) / key
        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / ATTEMPTS, "a") as f:
            f.write(f"{os.getpid()}\n")
        return len((folder / ATTEMPTS).read_text().split())

    def finish(self, key: str) -> None:
        shutil.rmtree(Path(self.root) / key, ignore_errors=True)


def domain_sweep_file(sweeps: Path, domain: str) -> Path:
    return sweeps / f"{domain}.json"


def read_domain_sweep(sweeps: Path, domain: str) -> list[dict[str, Any]]:
    """The runs already in data/sweeps/<domain>.json (none if there is no file), read to be
    rewritten."""
    path = domain_sweep_file(sweeps, domain)
    if not path.is_file():
        return []
    return list(read_json(path, "sweep", rewritten=True).get("runs", []))


def write_domain_sweep(
    sweeps: Path, domain: str, runs: list[dict[str, Any]], summary: list[dict[str, Any]]
) -> Path:
    """data/sweeps/<domain>.json: every run, and their summary over seeds."""
    path = domain_sweep_file(sweeps, domain)
    write_json(path, {"domain": domain, "runs": runs, "summary": summary})
    return path
