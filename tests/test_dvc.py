"""A real `dvc repro` on a tiny params file, and what a changed setting reruns."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from .conftest import REPO

_TRAIN = {
    "hidden": "linear", "activation": "leaky_relu", "lr": 0.01, "batch_size": 64,
    "max_epochs": 30, "patience": 5, "val_fraction": 0.3, "seed": 0,
}  # fmt: skip
TINY = {
    "cartpole": {
        "env_id": "CartPole-v1",
        "demos": {"episodes": 2, "max_transitions": 100, "seed": 1},
        "explore": {"steps": 400, "seed": 0},
        "inverse_model": {"agent_features": "all", **_TRAIN},
        "policy": dict(_TRAIN),
        "evaluate": {"episodes": 3, "seed": 5},
    }
}


def _dvc(folder: Path, *args: str) -> str:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    r = subprocess.run(
        [sys.executable, "-m", "dvc", *args], cwd=folder, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout + r.stderr


def _ran(output: str) -> set[str]:
    return set(re.findall(r"Running stage '([^']+)'", output))


def test_repro_and_selective_rerun(tmp_path):
    shutil.copy(REPO / "dvc.yaml", tmp_path / "dvc.yaml")
    shutil.copytree(REPO / "data" / "experts" / "cartpole", tmp_path / "data/experts/cartpole")
    params = {"domains": TINY}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    _dvc(tmp_path, "init", "--no-scm", "-q")

    first = _ran(_dvc(tmp_path, "repro"))
    assert first == {
        f"{s}@cartpole"
        for s in (
            "demos",
            "explore",
            "fit-inverse-model",
            "infer-demo-actions",
            "score-inference",
            "behavioral-clone",
            "evaluate",
        )
    }
    metrics = yaml.safe_load((tmp_path / "data/cartpole/metrics/evaluate.json").read_text())
    for key in (
        "mean_return",
        "stderr_return",
        "episodes",
        "expert_return",
        "random_return",
        "normalized_score",
    ):
        assert key in metrics
    assert _ran(_dvc(tmp_path, "repro")) == set()  # nothing changed, nothing reruns

    params["domains"]["cartpole"]["inverse_model"]["lr"] = 0.02
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    second = _ran(_dvc(tmp_path, "repro"))
    assert "fit-inverse-model@cartpole" in second
    assert "explore@cartpole" not in second and "demos@cartpole" not in second
    assert {"infer-demo-actions@cartpole", "behavioral-clone@cartpole"} <= second

    params["domains"]["cartpole"]["evaluate"]["episodes"] = 4
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    assert _ran(_dvc(tmp_path, "repro")) == {"evaluate@cartpole"}
