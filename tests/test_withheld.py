"""The learner never reads the demonstrator's actions: no BCO stage opens the withheld file."""

from __future__ import annotations

import shutil
import sys

import pyarrow.parquet as pq
import pytest
import yaml

from .conftest import REPO

WITHHELD_MARK = "withheld"
_watching: list[str] = []


def _audit(event: str, args: tuple) -> None:
    if _watching and event == "open" and WITHHELD_MARK in str(args[0]):
        _watching.append(str(args[0]))


sys.addaudithook(_audit)  # Python-level opens; parquet reads are watched by the patches below


@pytest.fixture
def opened(monkeypatch):
    """Record every file path the code under test opens through Python or pyarrow."""
    seen: list[str] = []
    real_read, real_file = pq.read_table, pq.ParquetFile

    def read_table(source, *a, **k):
        seen.append(str(source))
        return real_read(source, *a, **k)

    def parquet_file(source, *a, **k):
        seen.append(str(source))
        return real_file(source, *a, **k)

    monkeypatch.setattr(pq, "read_table", read_table)
    monkeypatch.setattr(pq, "ParquetFile", parquet_file)
    _watching[:] = ["watching"]
    yield seen
    seen.extend(_watching[1:])
    _watching.clear()


def test_bco_stages_never_open_withheld_actions(cli, cartpole_run, tmp_path, opened):
    folder = tmp_path / "run"
    shutil.copytree(cartpole_run.folder, folder)
    assert (folder / "demo_actions.withheld.parquet").exists()
    fast = ["--max-epochs", "50", "--patience", "5"]
    steps = [
        # strategy auto reads the demo states, and only them
        [
            "explore",
            "--steps",
            "300",
            "--strategy",
            "auto",
            "--demos",
            str(folder / "demos.parquet"),
            "--out",
            str(folder / "exploration.parquet"),
        ],
        ["fit-inverse-model", "--transitions", str(folder / "exploration.parquet"), *fast],
        ["infer-demo-actions", "--demos", str(folder / "demos.parquet")],
        ["behavioral-clone", "--inferred", str(folder / "inferred_actions.parquet"), *fast],
        [
            "evaluate",
            "--policy",
            str(folder / "policy.safetensors"),
            "--episodes",
            "3",
            "--expert-summary",
            str(cartpole_run.expert_summary),
        ],
    ]
    for args in steps:
        r = cli(*args)
        assert r.code == 0, (args, r.err)
    assert any("demos.parquet" in p for p in opened)  # the watch does see reads
    assert not [p for p in opened if WITHHELD_MARK in p]


def test_audit_is_the_reader_of_withheld_actions(cli, cartpole_run, tmp_path, opened):
    """Positive control for the watch above: the audit stage does open the file."""
    folder = tmp_path / "run"
    shutil.copytree(cartpole_run.folder, folder)
    r = cli(
        "fit-inverse-model",
        "--transitions",
        str(folder / "exploration.parquet"),
        "--max-epochs",
        "20",
    )
    assert r.code == 0, r.err
    assert cli("infer-demo-actions", "--demos", str(folder / "demos.parquet")).code == 0
    r = cli("score-inference", "--inferred", str(folder / "inferred_actions.parquet"))
    assert r.code == 0, r.err
    assert [p for p in opened if WITHHELD_MARK in p]


def test_pipeline_wires_withheld_actions_only_into_audits():
    stages = {}
    for pipeline in ("dvc.yaml", "paper/dvc.yaml"):  # the tool, and the paper's study
        stages.update(yaml.safe_load((REPO / pipeline).read_text())["stages"])
    bodies = {name: stage.get("do", stage) for name, stage in stages.items()}  # foreach or matrix
    assert any(name.startswith("bco-alpha-") for name in bodies)
    readers = {
        name
        for name, body in bodies.items()
        if WITHHELD_MARK in str(body.get("deps", []))
        or (WITHHELD_MARK in str(body["cmd"]) and name != "demos")
    }
    # the audit, and by design the baselines that use actions: BC, GAIL and FEM (not GAIfO)
    assert readers == {"score-inference", "bc", "gail", "fem"}
