"""A user's own environment, in a package of their own project, through the whole tool.

The project folder holds `myenvs/point.py`, which registers `Point-v0` on import; params.yaml
names it `myenvs.point:Point-v0`. Nothing is installed and PYTHONPATH is not set: the expert is
trained and `dvc repro` runs from the project folder, as a user would type it.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import yaml

from .test_dvc import BCO0_AND_BC_STAGES, TINY, _ran

POINT_ENV = '''
import gymnasium as gym
import numpy as np


class PointEnv(gym.Env):
    """A point on a line, pushed left or right; the reward is its distance to 0, negated."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self.action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.uniform(-1.0, 1.0)
        return np.array([self.x], np.float32), {}

    def step(self, action):
        self.x += 0.1 if action == 1 else -0.1
        return np.array([self.x], np.float32), -abs(self.x), False, False, {}


gym.register(id="Point-v0", entry_point=PointEnv, max_episode_steps=30)
'''


def _project(folder: Path) -> dict:
    (folder / "myenvs").mkdir(parents=True)
    (folder / "myenvs" / "__init__.py").write_text("")
    (folder / "myenvs" / "point.py").write_text(POINT_ENV)
    domain = copy.deepcopy(TINY["cartpole"])
    domain["env_id"] = "myenvs.point:Point-v0"
    domain["demos"] = {"episodes": 3, "used": 3, "max_transitions": 30, "seed": 1}
    domain["expert"] = {
        "eval_episodes": 5,
        "hyperparams": {"policy": "MlpPolicy", "n_envs": 2, "n_timesteps": 2048, "n_steps": 256},
    }
    params = {"domains": {"point": domain}, "bco_alpha": {"alphas": [0.01]}}
    (folder / "params.yaml").write_text(yaml.safe_dump(params))
    (folder / "paper").mkdir()
    study = {"adversarial": {"defaults": {}, "domains": {"point": {}}}}
    (folder / "paper" / "params.yaml").write_text(yaml.safe_dump(study))
    return params


def _run(folder: Path, *cmd: str) -> str:
    """A console script of this environment, in the project folder, with no PYTHONPATH."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    r = subprocess.run(list(cmd), cwd=folder, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout + r.stderr


def test_an_environment_of_the_users_own_package_runs_through_dvc_repro(tmp_path):
    _project(tmp_path)
    _run(tmp_path, "bco", "expert", "train", "point")
    assert (tmp_path / "data" / "experts" / "point" / "policy.safetensors").is_file()
    _run(tmp_path, "bco", "generate-dvc")
    _run(tmp_path, "dvc", "init", "--no-scm", "-q")

    ran = _ran(_run(tmp_path, "dvc", "repro"))
    assert ran == {f"{s}@point" for s in (*BCO0_AND_BC_STAGES, "bco-alpha")} | {"check-params"}
    metrics = tmp_path / "data" / "point" / "metrics"
    evaluate = json.loads((metrics / "evaluate.json").read_text())
    assert evaluate["episodes"] == 3 and "normalized_score" in evaluate
    # A point moved by +-0.1 and never stopped: every action follows from (s, s') exactly.
    assert json.loads((metrics / "inference.json").read_text())["accuracy"] == 1.0


def test_a_module_that_cannot_be_imported_is_one_line(tmp_path):
    _project(tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run(
        [Path(sys.executable).parent / "bco", "explore", "--env", "myenvz.point:Point-v0"],
        cwd=tmp_path, env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "error: environment 'myenvz.point:Point-v0': cannot import 'myenvz.point' (No module named "
        "'myenvz'); run from the folder that holds it, or pip install the package"
    ]
    assert not (tmp_path / "data").exists()
