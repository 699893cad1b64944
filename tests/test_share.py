"""Sharing an inverse model: dvc push / pull through a local-directory remote, `dvc get`,
`dvc artifacts get` and `dvc import` from another clone, then reuse with `--model`."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from bco import io
from bco.settings import DemosSettings
from bco.stages.demos import record_demos

from .conftest import REPO
from .test_dvc import TINY, write_project

IDM = "data/cartpole/inverse_model.safetensors"
GIT_ENV = {
    "GIT_AUTHOR_NAME": "bco tests", "GIT_AUTHOR_EMAIL": "tests@bco.invalid",
    "GIT_COMMITTER_NAME": "bco tests", "GIT_COMMITTER_EMAIL": "tests@bco.invalid",
}  # fmt: skip


def _run(folder: Path, *cmd: str) -> str:
    env = {**os.environ, **GIT_ENV}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    r = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True)
    assert r.returncode == 0, f"{cmd}: {r.stdout}{r.stderr}"
    return r.stdout + r.stderr


def _dvc(folder: Path, *args: str) -> str:
    return _run(folder, sys.executable, "-m", "dvc", *args)


def test_share_an_inverse_model_between_clones(tmp_path, cli):
    src, remote = tmp_path / "src", tmp_path / "remote"
    src.mkdir()
    write_project(src, {"domains": TINY, "bco_alpha": {"alphas": []}})
    _run(src, "git", "init", "-q")
    _dvc(src, "init", "-q")
    _dvc(src, "remote", "add", "-d", "store", str(remote))
    _dvc(src, "repro", "fit-inverse-model@cartpole")
    _run(src, "git", "add", "-A")
    _run(src, "git", "commit", "-qm", "inverse model")
    # A registered version (GTO's tag format) lets users ask for the model by name and version.
    _run(src, "git", "tag", "-a", "cartpole-inverse-model@v1.0.0", "-m", "first IDM")
    _dvc(src, "push")
    original = (src / IDM).read_bytes()

    # A second clone of the project pulls the model from the remote.
    clone = tmp_path / "clone"
    _run(tmp_path, "git", "clone", "-q", str(src), str(clone))
    assert not (clone / IDM).exists()
    _dvc(clone, "pull", IDM)
    assert (clone / IDM).read_bytes() == original

    # Anyone takes it from the project by path or by artifact name, without cloning it.
    user = tmp_path / "user"
    user.mkdir()
    _dvc(user, "get", str(src), IDM, "-o", "by_path.safetensors")
    _dvc(user, "artifacts", "get", str(src), "cartpole-inverse-model", "--rev", "v1.0.0",
         "-o", "by_name.safetensors")  # fmt: skip
    assert (user / "by_path.safetensors").read_bytes() == original
    assert (user / "by_name.safetensors").read_bytes() == original

    # A DVC project imports it, keeping track of where it came from (`dvc update` refreshes it).
    _run(user, "git", "init", "-q")
    _dvc(user, "init", "-q")
    _dvc(user, "import", str(src), IDM, "-o", "imported.safetensors")
    assert (user / "imported.safetensors").read_bytes() == original
    assert str(src) in (user / "imported.safetensors.dvc").read_text()

    # And `--model` applies the shared model to demos recorded elsewhere.
    model = io.read_model(user / "imported.safetensors", role="inverse_model")
    assert model.env.env_id == "CartPole-v1"
    expert = io.read_model(REPO / "data/experts/cartpole/policy.safetensors")
    demos, _ = record_demos(expert, DemosSettings(episodes=1, seed=5, max_transitions=50))
    io.write_demos(user / "demos.parquet", demos)
    shared = user / "imported.safetensors"
    r = cli("infer-demo-actions", "--demos", str(user / "demos.parquet"), "--model", str(shared),
            "--out", str(user / "inferred.parquet"))  # fmt: skip
    assert r.code == 0, r.err
    assert io.read_inferred(user / "inferred.parquet").model_sha256 == io.file_sha256(shared)
