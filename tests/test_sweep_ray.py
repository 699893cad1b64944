"""Runs tests/ray_sweep_cases.py (the sweep on Ray clusters) in a network namespace of its own.

Ray's servers bind to the machine's interface address even when told 127.0.0.1, and on the
project's machines only loopback may be reached, so every Ray process here runs inside
`unshare -n` with loopback up (root needed). Where Ray may bind freely, BCO_RAY_DIRECT=1 runs
the cases without the namespace."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import pytest

from .conftest import REPO

CASES = "tests/ray_sweep_cases.py"


def _command() -> list[str]:
    pytest_cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", CASES]
    if os.environ.get("BCO_RAY_DIRECT") == "1":
        return pytest_cmd
    if shutil.which("unshare") is None or os.geteuid() != 0:
        pytest.skip("needs root for `unshare -n` (or BCO_RAY_DIRECT=1 where Ray may bind)")
    return ["unshare", "-n", "sh", "-c", 'ip link set lo up; exec "$@"', "sh", *pytest_cmd]


def test_sweeps_on_ray_clusters():
    r = subprocess.run(_command(), cwd=REPO, capture_output=True, text=True, timeout=900)
    tail = (r.stdout + r.stderr)[-6000:]
    assert r.returncode == 0, tail
    assert re.search(r"\b3 passed\b", r.stdout) and "skipped" not in r.stdout, tail
