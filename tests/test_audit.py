"""`bco audit`: the report on an audit file, with and without the withheld true actions."""

from __future__ import annotations

import json
import shutil

from bco import io
from bco.stages.inverse_model import fit_inverse_model

from .conftest import FAST_TRAIN, LINEAR


def test_audit_reports_confidence_episodes_and_accuracy(cli, cartpole_run, tmp_path):
    exploration = io.read_transitions(cartpole_run.exploration)
    # A deliberately poor inverse model: the cart position alone carries no trace of this step's
    # push (the position update uses the old velocity), so some inferences are wrong.
    idm, _ = fit_inverse_model(exploration, (0,), arch=LINEAR, config=FAST_TRAIN, seed=0)
    folder = tmp_path / "run"
    folder.mkdir()
    shutil.copy(cartpole_run.withheld, folder / "demo_actions.withheld.parquet")
    io.write_model(folder / "idm.safetensors", idm)
    assert cli(
        "infer-demo-actions", "--demos", str(cartpole_run.demos),
        "--model", str(folder / "idm.safetensors"), "--out", str(folder / "sub/inferred.parquet"),
    ).code == 0  # fmt: skip

    # The withheld file is found in a parent folder.
    r = cli("audit", str(folder / "sub/inferred.parquet"), "--least", "4",
            "--out", str(tmp_path / "a.json"))  # fmt: skip
    assert r.code == 0, r.err
    report = json.loads((tmp_path / "a.json").read_text())
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    scored = io.read_inferred(folder / "sub/inferred.parquet")
    assert report["transitions"] == len(scored.actions)
    assert sum(e["transitions"] for e in report["episodes"]) == report["transitions"]
    confidences = [row["confidence"] for row in report["least_confident"]]
    assert len(confidences) == 4 and confidences == sorted(confidences)
    assert confidences[0] == float(scored.confidence.min())
    accuracy = report["score"]["accuracy"]
    assert 0 < accuracy < 1  # a weak model: some right, some wrong
    weighted = sum(e["accuracy"] * e["transitions"] for e in report["episodes"])
    assert abs(weighted / report["transitions"] - accuracy) < 1e-9
    assert "accuracy" in r.out and "least confident" in r.out

    r = cli("audit", str(folder / "sub/inferred.parquet"), "--without-true-actions",
            "--out", str(tmp_path / "b.json"), "--no-plot")  # fmt: skip
    assert r.code == 0 and "score" not in json.loads((tmp_path / "b.json").read_text())
    assert not (tmp_path / "b.png").exists()  # --no-plot: the JSON report only

    # The exploration's coverage of the demo transitions in the inverse model's input space.
    r = cli("audit", str(folder / "sub/inferred.parquet"), "--exploration",
            str(cartpole_run.exploration), "--model", str(folder / "idm.safetensors"),
            "--out", str(tmp_path / "c.json"))  # fmt: skip
    assert r.code == 0, r.err
    covered = json.loads((tmp_path / "c.json").read_text())
    assert 0 <= covered["exploration_coverage"] <= 1 and covered["exploration_demo_distance"] > 0


def test_audit_explains_an_auto_explorations_choice(cli, cartpole_run, tmp_path):
    """`bco audit --exploration` on an auto exploration lists every candidate with its probe's
    steps and scores and marks the chosen ones: the figures the file's metadata holds."""
    explored = tmp_path / "exploration.parquet"
    r = cli("explore", "--steps", "1000", "--strategy", "auto", "--demos", str(cartpole_run.demos),
            "--out", str(explored))  # fmt: skip
    assert r.code == 0, r.err
    meta = io.read_transitions(explored).meta
    said = " ".join(r.err.split())  # the terminal wraps long lines
    assert f"chosen by coverage of the demos: {', '.join(meta['chosen'])}" in said
    t = io.read_transitions(explored)
    idm, _ = fit_inverse_model(t, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    io.write_model(tmp_path / "idm.safetensors", idm)
    inferred = tmp_path / "inferred.parquet"
    r = cli("infer-demo-actions", "--demos", str(cartpole_run.demos),
            "--model", str(tmp_path / "idm.safetensors"), "--out", str(inferred))  # fmt: skip
    assert r.code == 0, r.err
    r = cli("audit", str(inferred), "--true-actions", str(cartpole_run.withheld), "--exploration",
            str(explored), "--model", str(tmp_path / "idm.safetensors"),
            "--out", str(tmp_path / "a.json"), "--no-plot")  # fmt: skip
    assert r.code == 0, r.err
    report = json.loads((tmp_path / "a.json").read_text())
    assert report["exploration_candidates"] == meta["candidates"]
    assert report["exploration_chosen"] == meta["chosen"]
    assert "exploration candidates (strategy auto)" in r.out
    for c in meta["candidates"]:
        assert c["label"] in r.out and f"{c['demo_distance']:.3f}" in r.out


def test_audit_refuses_a_file_that_is_not_an_audit_file(cli, cartpole_run, tmp_path):
    r = cli("audit", str(cartpole_run.demos), "--out", str(tmp_path / "x.json"))
    assert r.code == 2 and "expected a inferred actions file" in r.err
    assert not (tmp_path / "x.json").exists()
