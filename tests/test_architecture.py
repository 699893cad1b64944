"""The layout's rules, checked on the source: dependencies point one way (import-linter's
contracts), and modules and functions stay short enough to read."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import REPO

PACKAGE = REPO / "pipeline" / "bco"
MODULES = sorted(PACKAGE.rglob("*.py"))


def test_dependencies_point_one_way():
    """The import-linter contracts in pyproject.toml (layers, only `cli` imports `io`, analysis
    runs no stage) hold, lazy imports inside functions included."""
    done = subprocess.run(
        [Path(sys.executable).with_name("lint-imports"), "--no-cache"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:]


_IMPORT_EVERY_MODULE = """
import importlib, pkgutil, sys
import numpy, torch
from threadpoolctl import threadpool_info, threadpool_limits
threadpool_limits(limits=3, user_api="blas")
torch.set_num_threads(3)
def limits():
    blas = sorted((i["internal_api"], i["num_threads"]) for i in threadpool_info())
    return blas, torch.get_num_threads()
before = limits()
import bco
for module in pkgutil.walk_packages(bco.__path__, "bco."):
    if module.name != "bco.__main__":
        importlib.import_module(module.name)
print(before == limits(), before, limits())
"""


def test_importing_bco_leaves_the_callers_thread_limits_alone():
    """A library user's numpy and torch keep the thread counts they set, whatever of bco they
    import (the limits apply where bco computes: bco.threads)."""
    done = subprocess.run(
        [sys.executable, "-c", _IMPORT_EVERY_MODULE], capture_output=True, text=True, check=True
    )
    assert done.stdout.startswith("True"), done.stdout


def test_the_command_computes_on_fixed_threads_and_gives_them_back():
    import torch
    from threadpoolctl import threadpool_info, threadpool_limits

    from bco.threads import fixed_threads

    with threadpool_limits(limits=2, user_api="blas"):
        threads = torch.get_num_threads()
        torch.set_num_threads(2)
        try:
            with fixed_threads():
                blas = {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
                assert blas == {1}
                assert torch.get_num_threads() == 1
            assert torch.get_num_threads() == 2
            blas = {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
            assert blas == {2}
        finally:
            torch.set_num_threads(threads)


_TOUCHES_FILES = {
    "open", "write_text", "write_bytes", "read_text", "read_bytes", "mkdir", "unlink", "rmtree",
    "rename", "touch", "makedirs", "remove", "savefig",
}  # fmt: skip


def test_only_io_touches_files():
    """No module outside bco.io opens, reads, writes or deletes a file itself (the commands go
    through io's functions; the sweep driver is handed io's Scratch)."""
    found = []
    for path in MODULES:
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("io/"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            if isinstance(func, ast.Attribute):
                through_io = isinstance(func.value, ast.Name) and func.value.id == "io"
                if func.attr in _TOUCHES_FILES and not through_io:
                    found.append(f"{rel}:{node.lineno} .{func.attr}()")
            elif isinstance(func, ast.Name) and func.id in _TOUCHES_FILES:
                found.append(f"{rel}:{node.lineno} {func.id}()")
    assert found == []


_LAZY_TORCH = """
import sys
from bco.threads import fixed_threads
with fixed_threads():
    loaded = "torch" in sys.modules
    import torch
    print(loaded, torch.get_num_threads())
"""


def test_a_command_that_only_acts_loads_no_torch_and_a_training_one_gets_fixed_threads():
    """fixed_threads does not import torch (seconds per command); a torch first imported
    inside it, as a training core does, computes on the fixed count whatever the cores."""
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "BCO_TORCH_THREADS")}
    done = subprocess.run(
        [sys.executable, "-c", _LAZY_TORCH], capture_output=True, text=True, check=True, env=env
    )
    assert done.stdout.split() == ["False", "1"]


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_modules_and_functions_are_short(path):
    source = path.read_text()
    assert source.count("\n") <= 450
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            assert node.end_lineno - node.lineno < 80, f"{node.name} is too long"
