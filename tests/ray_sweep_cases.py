"""The sweep on Ray: a two-node cluster (ray.cluster_utils.Cluster) gives the serial results, a
worker killed mid-cell is rerun, a bad setting fails its cells only, an interrupted `bco sweep`
resumes with just the missing cells.

Not collected by itself: test_sweep_ray.py runs this file inside a network namespace of its
own, where Ray's servers can bind (see the README)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from bco import io
from bco.io.sweeps import Scratch
from bco.sweeps import driver

from .sweep_project import CELLS, computed, make_project, plans_and_inputs, serial_rows

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    return make_project(tmp_path_factory.mktemp("sweep"), broken=True)


@pytest.fixture(scope="module")
def reference(project):
    plans, inputs = plans_and_inputs(project)
    return serial_rows([p for p in plans if p.cell.domain == "cartpole"], inputs)


@pytest.fixture(scope="module")
def two_nodes():
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    driver.connect(cluster.address)
    _until_both_nodes_take_work()
    yield cluster
    ray.shutdown()
    cluster.shutdown()


def _until_both_nodes_take_work() -> None:
    """Warm both nodes as a long-running cluster's are: a worker that imports bco (torch)
    takes a second or two to start, and these test cells last a tenth of a second, so on a
    cold node the other one would have run them all before its worker is up."""

    @ray.remote(num_cpus=1, scheduling_strategy="SPREAD")
    def node() -> str:
        import bco.sweeps.cells  # noqa: F401  (torch, gymnasium, the stage cores)

        time.sleep(0.5)
        return ray.get_runtime_context().get_node_id()

    deadline = time.monotonic() + 60
    while len(set(ray.get([node.remote() for _ in range(4)]))) < 2:
        assert time.monotonic() < deadline, "the second node never ran a task"


def _sweep(project, scratch, **kwargs):
    plans, inputs = plans_and_inputs(project)
    saved = {}
    outcome = driver.run_sweep(
        plans, inputs, save=lambda plan, row: saved.update({plan.key: row}),
        scratch=Scratch(str(scratch)), model_hash=io.model_sha256, **kwargs,
    )  # fmt: skip
    return plans, saved, outcome


def test_two_nodes_give_the_serial_results_and_a_bad_setting_fails_alone(
    project, reference, two_nodes, tmp_path
):
    plans, saved, outcome = _sweep(project, tmp_path)
    cartpole = [p for p in plans if p.cell.domain == "cartpole"]
    assert len(cartpole) == CELLS
    assert {k: computed(r) for k, r in saved.items()} == reference
    assert len([n for n in ray.nodes() if n["Alive"]]) == 2
    # Which node runs which cell is Ray's choice: with cells of a tenth of a second one node
    # sometimes runs them all (1 run in 4 here), so the spread over nodes is measured with
    # seconds-long cells by a benchmark (scripts/benchmark_sweep.py in commit 0e7a435), not here.
    broken = [f for f in outcome.failures if f.plan.cell.domain == "broken"]
    assert len(broken) == len(outcome.failures) == 2  # its two seeds, nothing else
    for failure in broken:
        assert failure.message.startswith("BcoError: ") and "kwargs" in failure.message
        assert "\n" not in failure.message
    assert not any((tmp_path / key).exists() for key in saved)  # finished: scratch removed


def test_a_worker_killed_mid_cell_is_rerun_and_the_sweep_completes(
    project, reference, two_nodes, tmp_path
):
    killed: list[str] = []  # the key of a cell whose worker died mid-cell

    def kill_a_worker_mid_cell() -> None:
        # A cell removes its scratch folder when it finishes: a folder still there after its
        # process was killed means the kill landed mid-cell (else try the next cell).
        deadline, tried = time.monotonic() + 120, set()
        while not killed and time.monotonic() < deadline:
            for attempts in tmp_path.glob("*/attempts"):
                pids = attempts.read_text().split()
                # only cells that should finish: a failing cell keeps its folder anyway
                if not pids or attempts in tried or attempts.parent.name not in reference:
                    continue
                tried.add(attempts)
                try:
                    os.kill(int(pids[0]), signal.SIGKILL)
                except ProcessLookupError:
                    continue
                time.sleep(0.3)
                if attempts.parent.exists():
                    killed.append(attempts.parent.name)
                    return
            time.sleep(0.01)

    killer = threading.Thread(target=kill_a_worker_mid_cell)
    killer.start()
    _, saved, outcome = _sweep(project, tmp_path, retries=2)
    killer.join()
    assert killed, "no kill landed mid-cell"
    assert {k: computed(r) for k, r in saved.items()} == reference  # every cell, same numbers
    assert saved[killed[0]]["attempts"] >= 2  # the killed cell ran again
    assert all(f.plan.cell.domain == "broken" for f in outcome.failures)


@pytest.fixture(scope="module")
def slow_project(tmp_path_factory) -> Path:
    return make_project(tmp_path_factory.mktemp("slow"), slow=True)


def _bco_sweep(project: Path, out: Path) -> subprocess.Popen:
    args = ["--params", str(project / "params.yaml"), "--study",
            str(project / "paper" / "params.yaml"), "--data", str(project / "data"),
            "--out", str(out), "--num-cpus", "1"]  # fmt: skip
    return subprocess.Popen(
        [sys.executable, "-m", "bco", "sweep", *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=_default_sigint,
    )  # fmt: skip


def _default_sigint() -> None:
    """Ctrl-C as in a terminal: a shell without job control starts background jobs with SIGINT
    ignored, and a Python started so never raises KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_an_interrupted_sweep_resumes_with_only_the_missing_cells(
    slow_project, reference, tmp_path
):
    """Ctrl-C once the first cell is stored: the `slow` domain's cells (seconds each, against
    a tenth of a second for a cartpole cell) are still to run, so the sweep is interrupted
    for certain; the rerun runs only the missing cells and gives the uninterrupted numbers."""
    total = CELLS + 2  # the slow domain's BC cells, one per seed
    stored = tmp_path / "cells"
    first = _bco_sweep(slow_project, tmp_path)
    deadline = time.monotonic() + 180
    while not list(stored.glob("*/*.json")) and time.monotonic() < deadline:
        time.sleep(0.01)
    first.send_signal(signal.SIGINT)  # Ctrl-C
    out, _ = first.communicate(timeout=120)
    done_before = len(list(stored.glob("*/*.json")))
    assert first.returncode == 130, out
    assert 1 <= done_before < total, out
    second = _bco_sweep(slow_project, tmp_path)
    out, _ = second.communicate(timeout=300)
    assert second.returncode == 0, out
    assert f"{total} cells: {done_before} finished, {total - done_before} to run" in out
    assert f"{total - done_before} cells finished, 0 failed in " in out
    rows = {p.stem: json.loads(p.read_text())["row"] for p in stored.glob("*/*.json")}
    assert len(rows) == total and all(row["cell"] == key for key, row in rows.items())
    # The command keys cells by the real code version, the reference by a test one.
    plans, _ = plans_and_inputs(slow_project)
    expected = {p.cell: _without_key(reference[p.key]) for p in plans if p.key in reference}
    assert len(expected) == CELLS  # the cartpole cells: the same settings as `project`'s
    got = {_cell(row): _without_key(computed(row)) for row in rows.values()}
    assert {c: r for c, r in got.items() if c.domain == "cartpole"} == expected
    summary = json.loads((tmp_path / "slow.json").read_text())["summary"]
    assert sum(s["seeds"] for s in summary) == 2


def _without_key(row):
    return {k: v for k, v in row.items() if k != "cell"}


def _cell(row):
    from bco.sweeps.grid import Cell

    return Cell(row["domain"], row["method"], row["demos"], row["seed"], row["alpha"])
