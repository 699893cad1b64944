"""A real `dvc repro` of a project that has demos and no expert: params.yaml names a demo file
per format family (npz, HDF5, a LeRobot parquet folder, Minari, MCAP) and no expert at all.
A file with actions and rewards (npz) runs every stage of BCO, the audit included, and
evaluates against its demonstrator; a states-only file (MCAP) runs BCO(0) and BCO(alpha)
against reference.demonstrator_return; the other families are imported by their own stage
(their chain is the npz one's). Changing a file reruns its import and what reads the demos."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from bco.envs import EnvSpec
from bco.io.interop import write_minari

from .test_dvc import TINY, _dvc, _ran
from .test_import_formats import _d4rl, _lerobot, _sb3, episodes  # noqa: F401 (fixture)

_STATES_ONLY = ("import-state-demos", "explore", "fit-inverse-model", "infer-demo-actions",
                "behavioral-clone", "evaluate", "bco-alpha")  # fmt: skip
_WITH_ACTIONS = ("import-demos", "explore", "fit-inverse-model", "infer-demo-actions",
                 "score-inference", "behavioral-clone", "evaluate", "bco-alpha")  # fmt: skip
# BC (`bc`, `evaluate-bc`) runs the same commands as for recorded demos, on the same withheld
# file: tests/test_pipelines.py checks that an imported domain with actions gets it.


def _mcap(path: Path, eps) -> None:
    from mcap.writer import Writer

    with path.open("wb") as out:
        writer = Writer(out)
        writer.start()
        schema = writer.register_schema(name="s", encoding="jsonschema", data=b"{}")
        channel = writer.register_channel("/arm", message_encoding="json", schema_id=schema)
        t = 0
        for e, traj in enumerate(eps):
            for state in traj.obs:
                msg = json.dumps({"episode": e, "joints": state.tolist()}).encode()
                writer.add_message(channel, log_time=t, publish_time=t, data=msg)
                t += 20_000_000
        writer.finish()


def _domain(source: str, **sections) -> dict:
    tiny = {k: v for k, v in TINY["cartpole"].items() if k != "expert"}
    return {**tiny, "demos": {"source": source, "used": 2}, **sections}


def test_a_project_without_an_expert_runs_from_its_demo_files(tmp_path, episodes):  # noqa: F811
    eps = episodes[:2]
    demos = tmp_path / "demos"
    demos.mkdir()
    _sb3(demos / "rollouts.npz", eps)
    _d4rl(demos / "expert.hdf5", eps)
    _lerobot(demos / "lerobot", eps)
    write_minari(demos / "minari", "pole/expert-v0", EnvSpec("CartPole-v1").describe(), eps)
    _mcap(demos / "arm.mcap", eps)
    params = {
        "domains": {
            "npz": _domain("demos/rollouts.npz"),
            "hdf5": _domain("demos/expert.hdf5"),
            "lerobot": _domain("demos/lerobot"),
            "minari": _domain("demos/minari/pole/expert-v0"),
            "mcap": _domain(
                "demos/arm.mcap",
                import_demos={"topic": "/arm", "fields": "joints"},
                reference={"demonstrator_return": 200.0},
            ),
        },
        "bco_alpha": {"alphas": [0.01]},
    }
    (tmp_path / "paper").mkdir()
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    (tmp_path / "paper" / "params.yaml").write_text(
        yaml.safe_dump({"adversarial": {"domains": {}}})
    )
    (tmp_path / "data" / "sweeps").mkdir(parents=True)
    r = subprocess.run([sys.executable, "-m", "bco", "generate-dvc", "--root", str(tmp_path)],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "data" / "experts").exists()
    _dvc(tmp_path, "init", "--no-scm", "-q")

    chains = [f"{s}@npz" for s in _WITH_ACTIONS] + [f"{s}@mcap" for s in _STATES_ONLY]
    imports = [f"import-demos@{d}" for d in ("hdf5", "lerobot", "minari")]
    ran = _ran(_dvc(tmp_path, "repro", *chains, *imports))
    assert ran == {"check-params", *chains, *imports}

    metrics = tmp_path / "data" / "npz" / "metrics"
    evaluation = json.loads((metrics / "evaluate.json").read_text())
    assert evaluation["reference"] == "demonstrator" and evaluation["expert_return"] is None
    assert evaluation["demonstrator_return"] == np.mean([t.rews.sum() + 7 for t in eps])
    share = (evaluation["mean_return"] - evaluation["random_return"]) / (
        evaluation["demonstrator_return"] - evaluation["random_return"]
    )
    assert evaluation["share_of_demonstrator"] == evaluation["normalized_score"]
    assert abs(evaluation["share_of_demonstrator"] - share) < 1e-12
    assert json.loads((metrics / "inference.json").read_text())["accuracy"] >= 0.99
    alpha = json.loads((tmp_path / "data/mcap/metrics/bco_alpha.json").read_text())
    assert alpha["reference"] == "demonstrator" and alpha["demonstrator_return"] == 200.0
    for domain in ("hdf5", "lerobot", "minari"):
        assert (tmp_path / "data" / domain / "demo_actions.withheld.parquet").is_file()

    # Another file: its import reruns, and what reads the demos follows (here up to the
    # inference: the rest would follow it alike, and `dvc status` says they are stale). The
    # exploration, chosen by the demos (`strategy: auto`), and so the inverse model follow too.
    _mcap(demos / "arm.mcap", episodes[1:3])
    again = _ran(_dvc(tmp_path, "repro", "infer-demo-actions@mcap"))
    assert again == {"import-state-demos@mcap", "explore@mcap", "fit-inverse-model@mcap",
                     "infer-demo-actions@mcap"}  # fmt: skip
    stale = _dvc(tmp_path, "status", *chains, *imports)
    stale_stages = set(re.findall(r"^(\S+@\S+):", stale, re.M))
    assert stale_stages == {f"{s}@mcap" for s in ("behavioral-clone", "evaluate", "bco-alpha")}
