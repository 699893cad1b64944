"""A real `dvc repro` on a tiny params file, and what a changed setting reruns."""

from __future__ import annotations

import copy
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
        "demos": {"episodes": 2, "used": 2, "max_transitions": 100, "seed": 1},
        "explore": {"steps": 400, "seed": 0},
        "inverse_model": {"agent_features": "all", "std_head": "fixed", **_TRAIN},
        "policy": {"weighting": "none", "drop_fraction": 0.1, **_TRAIN},
        "evaluate": {"episodes": 3, "seed": 5},
        "expert": {
            "hyperparams": {
                "policy": "MlpPolicy",
                "n_envs": 2,
                "n_timesteps": 0,
                "n_steps": 64,
                "batch_size": 128,
            }
        },
        "bco_alpha": {
            "alpha": 0.01,
            "demo_counts": [1],
            "max_iterations": 2,
            "patience": 5,
            "eval_episodes": 2,
            "refit_max_epochs": 5,
            "refit_patience": 2,
            "refit_samples": 0,
            "judge": "shared",
            "seed": 0,
        },
    }
}


STUDY = {
    "adversarial": {
        "defaults": {
            "timesteps": 128, "eval_every": 128, "eval_episodes": 2, "disc_hidden": "16",
            "disc_lr": 0.001, "disc_epochs": 1, "fem_decay": 0.9, "reward_sign": "positive",
            "reward_features": "all", "seed": 0,
        },
        "domains": {"cartpole": {}},
    }
}  # fmt: skip


BCO0_AND_BC_STAGES = (
    "demos",
    "explore",
    "fit-inverse-model",
    "infer-demo-actions",
    "score-inference",
    "behavioral-clone",
    "evaluate",
    "bc",
    "evaluate-bc",
)
"""The tool's per-domain stages of BCO(0) and BC, in pipeline order."""


def write_project(folder: Path, params: dict, study: dict | None = None) -> None:
    """A project with these params, its generated dvc.yaml files and the CartPole expert."""
    (folder / "paper").mkdir(parents=True, exist_ok=True)
    (folder / "params.yaml").write_text(yaml.safe_dump(params))
    (folder / "paper" / "params.yaml").write_text(yaml.safe_dump(study or STUDY))
    (folder / "data" / "sweeps").mkdir(parents=True, exist_ok=True)
    if not (folder / "data/experts/cartpole").exists():
        shutil.copytree(REPO / "data" / "experts" / "cartpole", folder / "data/experts/cartpole")
    r = subprocess.run(
        [sys.executable, "-m", "bco", "generate-dvc", "--root", str(folder)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr


def _dvc(folder: Path, *args: str) -> str:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    r = subprocess.run(
        [sys.executable, "-m", "dvc", *args], cwd=folder, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout + r.stderr


def _ran(output: str) -> set[str]:
    return set(re.findall(r"Running stage '([^']+)'", output))


def _changed(status: str) -> set[str]:
    """The stages `dvc status` lists (its lines that name a stage end with a colon)."""
    return {line[:-1] for line in status.splitlines() if line and not line[0].isspace()
            and line.endswith(":")}  # fmt: skip


def test_repro_and_selective_rerun(tmp_path):
    params = {"domains": copy.deepcopy(TINY), "bco_alpha": {"alphas": [0.01]}}
    write_project(tmp_path, params)
    _dvc(tmp_path, "init", "--no-scm", "-q")

    # A plain `dvc repro` is the tool: BCO(0), BC and one BCO(alpha) run, no adversarial stage
    # and not Table 1's grid.
    first = _ran(_dvc(tmp_path, "repro"))
    assert first == {f"{s}@cartpole" for s in (*BCO0_AND_BC_STAGES, "bco-alpha")} | {"check-params"}
    # `dvc repro -P` adds the paper's study: the adversarial baselines, Table 1, the report.
    study = {f"paper/dvc.yaml:{kind}{m}@cartpole" for m in ("gail", "gaifo", "fem")
             for kind in ("", "evaluate-")}  # fmt: skip
    table1 = {"paper/dvc.yaml:bco-alpha-cartpole@0.01-1", "paper/dvc.yaml:report"}
    assert _ran(_dvc(tmp_path, "repro", "-P")) == study | table1
    assert (tmp_path / "reports" / "figures" / "interactions.png").is_file()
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
    assert _ran(_dvc(tmp_path, "repro", "-P")) == set()  # nothing changed, nothing reruns
    for metrics in ("bco_alpha.json", "bco_alpha/a0.01-d1.json"):
        improve = yaml.safe_load((tmp_path / "data/cartpole/metrics" / metrics).read_text())
        for key in ("normalized_score", "post_demo_interactions", "total_interactions"):
            assert key in improve

    # A new Table 1 alpha runs its own BCO(alpha) stage and nothing of BCO(0) or the tool's run.
    params["bco_alpha"]["alphas"] = [0.01, 0.02]
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    assert "bco-alpha-cartpole@0.02-1" in _dvc(tmp_path, "status", "paper/dvc.yaml")
    assert _ran(_dvc(tmp_path, "repro", "-P")) == {
        "check-params", "paper/dvc.yaml:bco-alpha-cartpole@0.02-1", "paper/dvc.yaml:report"
    }  # fmt: skip
    # The tool's alpha reruns the tool's run alone.
    params["domains"]["cartpole"]["bco_alpha"]["alpha"] = 0.02
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    assert _ran(_dvc(tmp_path, "repro", "-P")) == {
        "check-params", "bco-alpha@cartpole", "paper/dvc.yaml:report"
    }  # fmt: skip

    params["domains"]["cartpole"]["inverse_model"]["lr"] = 0.02
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    second = _ran(_dvc(tmp_path, "repro", "-P"))
    assert "fit-inverse-model@cartpole" in second
    assert "explore@cartpole" not in second and "demos@cartpole" not in second
    assert "bc@cartpole" not in second  # BC does not use the inverse model
    assert not {f"paper/dvc.yaml:{m}@cartpole" for m in ("gail", "gaifo", "fem")} & second
    assert {"infer-demo-actions@cartpole", "behavioral-clone@cartpole"} <= second
    table1 = {f"paper/dvc.yaml:bco-alpha-cartpole@{a}-1" for a in (0.01, 0.02)}
    assert {"bco-alpha@cartpole", *table1} <= second  # a new BCO(0) inverse model

    # One adversarial method's own setting reruns that method alone.
    study = yaml.safe_load((tmp_path / "paper" / "params.yaml").read_text())
    study["adversarial"]["defaults"]["fem_decay"] = 0.8
    (tmp_path / "paper" / "params.yaml").write_text(yaml.safe_dump(study))
    # (FEM's first update ignores the decay, so at this budget its policy, and so its
    # evaluation, may not change: DVC then skips the evaluation.)
    third = _ran(_dvc(tmp_path, "repro", "-P"))
    assert {"check-params", "paper/dvc.yaml:fem@cartpole", "paper/dvc.yaml:report"} <= third
    assert third <= {"check-params", "paper/dvc.yaml:fem@cartpole",
                     "paper/dvc.yaml:evaluate-fem@cartpole", "paper/dvc.yaml:report"}  # fmt: skip

    # The evaluation protocol is a setting of every evaluating stage, BCO(alpha)'s final one
    # included: each reads it as a parameter, so `dvc status` names them all before anything
    # runs (the report, downstream of their metrics, follows them), and nothing else.
    params["domains"]["cartpole"]["evaluate"]["episodes"] = 4
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    assert _changed(_dvc(tmp_path, "status", "dvc.yaml", "paper/dvc.yaml")) == {
        "check-params",
        "evaluate@cartpole",
        "evaluate-bc@cartpole",
        "paper/dvc.yaml:evaluate-gail@cartpole",
        "paper/dvc.yaml:evaluate-gaifo@cartpole",
        "paper/dvc.yaml:evaluate-fem@cartpole",
        "bco-alpha@cartpole",
        "paper/dvc.yaml:bco-alpha-cartpole@0.01-1",
        "paper/dvc.yaml:bco-alpha-cartpole@0.02-1",
    }


def test_a_bad_params_file_stops_repro_before_any_work(tmp_path):
    write_project(tmp_path, {"domains": TINY, "bco_alpha": {"alphas": [0.01]}})
    # A key no command reads (DVC alone would ignore it: only interpolated keys are looked up).
    domains = {"cartpole": {**TINY["cartpole"], "explore": {"steps": 400, "seed": 0, "sed": 3}}}
    (tmp_path / "params.yaml").write_text(
        yaml.safe_dump({"domains": domains, "bco_alpha": {"alphas": [0.01]}})
    )
    _dvc(tmp_path, "init", "--no-scm", "-q")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    r = subprocess.run(
        [sys.executable, "-m", "dvc", "repro"], cwd=tmp_path, env=env, capture_output=True,
        text=True,
    )  # fmt: skip
    assert r.returncode != 0
    assert "error: params.yaml: domains.cartpole.explore.sed: unknown key" in r.stderr + r.stdout
    assert _ran(r.stdout + r.stderr) == {"check-params"}
    assert not (tmp_path / "data" / "cartpole").exists()
