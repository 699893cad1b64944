"""A process killed with SIGKILL leaves no artifact behind, and what a kill mid-write leaves is
removed by the next run of the same stage; files honour the umask."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bco import io

from .conftest import REPO

EXPERT = REPO / "data" / "experts" / "cartpole"


# `bco ARGS` whose progress bars also write the file named by $BCO_TEST_STARTED at their first
# advance: the observable sign that the command is inside its work, on a machine of any speed.
REPORT_FIRST_ADVANCE = """
import contextlib, os, pathlib, sys
import bco.cli.ui as ui
from bco.cli import stages

real = ui.progress_bar

@contextlib.contextmanager
def reporting(description, total):
    with real(description, total) as advance:
        def first(n):
            advance(n)
            pathlib.Path(os.environ["BCO_TEST_STARTED"]).touch()
        yield first

stages.progress_bar = reporting
from bco.cli import main
main(sys.argv[1:])
"""


def _bco_reporting_start(started: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "BCO_TEST_STARTED": str(started)}
    return subprocess.Popen(
        [sys.executable, "-c", REPORT_FIRST_ADVANCE, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )


def _wait_for(path: Path, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    """Until `path` exists; fails if the process ends first or the timeout passes."""
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"no progress within {timeout} s"
        time.sleep(0.01)


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


LONG = {
    "explore": ["explore", "--steps", "50000000", "--strategy", "fixed", "--out", "{o}/t.parquet"],
    "fit": ["fit-inverse-model", "--transitions", "{i}", "--max-epochs", "1000000",
            "--patience", "1000000", "--out", "{o}/m.safetensors", "--metrics-out", "{o}/m.json"],
    "evaluate": ["evaluate", "--policy", str(EXPERT / "policy.safetensors"), "--episodes",
                 "100000", "--expert-summary", str(EXPERT / "expert.json"),
                 "--out", "{o}/r.parquet", "--metrics-out", "{o}/e.json"],
}  # fmt: skip
SHORT = {
    "explore": ["--steps", "300"],
    "fit": ["--max-epochs", "3"],
    "evaluate": ["--episodes", "2"],
}


@pytest.mark.parametrize("stage", sorted(LONG))
def test_kill_9_during_the_work_leaves_nothing(stage, cartpole_run, tmp_path):
    out, started = tmp_path / "out", tmp_path / "started"
    args = [a.format(o=out, i=cartpole_run.exploration) for a in LONG[stage]]
    proc = _bco_reporting_start(started, *args)
    _wait_for(started, proc)  # inside the work: its progress has advanced once
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists() or _listing(out) == []
    # The rerun (shorter) succeeds and leaves exactly its outputs.
    again = args + SHORT[stage]
    done = subprocess.run([sys.executable, "-m", "bco", *again], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    expected = sorted(Path(a).name for a in args if a.startswith(str(out)))
    assert _listing(out) == expected


KILL_AT_RENAME = """
import os, signal, sys
os.replace = lambda *a, **k: os.kill(os.getpid(), signal.SIGKILL)  # dies as the write finishes
from bco.cli import main
main(sys.argv[1:])
"""


def test_kill_9_mid_write_leaves_a_temporary_that_the_next_run_removes(tmp_path):
    out = tmp_path / "t.parquet"
    args = ["explore", "--steps", "300", "--strategy", "fixed", "--out", str(out)]
    killed = subprocess.run([sys.executable, "-c", KILL_AT_RENAME, *args], capture_output=True)
    assert killed.returncode == -signal.SIGKILL
    left = _listing(tmp_path)
    assert not out.exists() and left and all(n.startswith(".t.parquet.bco-") for n in left)
    # The next command that writes into the folder removes them, whatever its own target.
    args[-1] = str(tmp_path / "other.parquet")
    done = subprocess.run([sys.executable, "-m", "bco", *args], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert _listing(tmp_path) == ["other.parquet"]  # the leftovers of the killed run are gone


def test_a_live_writers_temporary_is_left_alone(tmp_path):
    target = tmp_path / "x.json"
    live = tmp_path / f".x.json.bco-{os.getpid()}-abc.tmp"
    live.write_text("{}")
    dead = tmp_path / ".x.json.bco-999999999-abc.tmp"  # beyond any pid this machine gives
    dead.write_text("{}")
    users = tmp_path / ".x.json.bco-notes.tmp"  # not of the tool's naming: never touched
    users.write_text("mine")
    io.write_json(target, {"a": 1})
    assert live.exists() and not dead.exists() and target.exists() and users.exists()


MODES = [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700)]


@pytest.mark.parametrize(("umask", "file_mode", "folder_mode"), MODES)
def test_outputs_honour_the_umask(cli, cartpole_run, tmp_path, umask, file_mode, folder_mode):
    previous = os.umask(umask)
    try:
        idm, run, metrics = tmp_path / "idm.safetensors", tmp_path / "run", tmp_path / "m.json"
        r = cli(
            "fit-inverse-model",
            "--transitions",
            str(cartpole_run.exploration),
            "--max-epochs",
            "5",
            "--out",
            str(idm),
            "--metrics-out",
            str(tmp_path / "i.json"),
        )
        assert r.code == 0, r.err
        r = cli(
            "bco-alpha",
            "--exploration",
            str(cartpole_run.exploration),
            "--demos",
            str(cartpole_run.demos),
            "--inverse-model",
            str(idm),
            "--expert-summary",
            str(cartpole_run.expert_summary),
            "--max-iterations",
            "1",
            "--eval-episodes",
            "1",
            "--final-episodes",
            "1",
            "--max-epochs",
            "5",
            "--out",
            str(run),
            "--metrics-out",
            str(metrics),
        )
        assert r.code == 0, r.err
    finally:
        os.umask(previous)
    for path in (
        idm,
        metrics,
        run / "policy_best.safetensors",
        run / "inferred" / "iteration-000.parquet",
    ):
        assert (path.stat().st_mode & 0o777) == (folder_mode if path.is_dir() else file_mode)
    assert (run.stat().st_mode & 0o777) == folder_mode
