"""The layout's rules, checked on the source: dependencies point one way, and only `cli` and
`io` itself import `io`; modules and functions stay short enough to read."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from .conftest import REPO

PACKAGE = REPO / "pipeline" / "bco"
MODULES = sorted(PACKAGE.rglob("*.py"))


def _part(path: Path) -> str:
    """The top-level part a module belongs to: 'cli', 'io', 'stages', ... or 'core'."""
    relative = path.relative_to(PACKAGE)
    if relative.name == "__main__.py":
        return "cli"  # `python -m bco` is the command line
    return relative.parts[0] if len(relative.parts) > 1 else "core"


def _imports(path: Path) -> set[str]:
    """Every bco module the file imports, at any depth (lazy imports included)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("bco"):
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names if a.name.startswith("bco"))
    return names


# What each part may import besides the core modules (and itself).
ALLOWED = {
    "core": set(),
    "stages": set(),
    "baselines": {"stages"},
    "analysis": set(),
    "sweeps": {"stages", "baselines", "analysis"},
    "io": set(),
    "cli": {"io", "stages", "baselines", "analysis", "sweeps"},
}
PARTS = {"cli", "io", "stages", "baselines", "analysis", "sweeps"}


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_dependencies_point_one_way(path):
    part = _part(path)
    used = {
        name.split(".")[1]
        for name in _imports(path)
        if name.count(".") >= 1 and name.split(".")[1] in PARTS
    }
    assert used <= ALLOWED[part] | {part}, f"{part} module imports {used - ALLOWED[part]}"


def test_the_rule_catches_a_violation(tmp_path):
    """The check above sees lazy imports inside functions too."""
    bad = tmp_path / "x.py"
    bad.write_text("def f():\n    from bco.io import read_demos\n")
    assert "bco.io" in _imports(bad)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_modules_and_functions_are_short(path):
    source = path.read_text()
    assert source.count("\n") <= 450
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            assert node.end_lineno - node.lineno < 80, f"{node.name} is too long"
