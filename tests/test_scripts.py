"""Every script in scripts/ is a maintained tool: each answers --help and does one small real
run here, on a tiny CartPole project (the mkdocs hook, which has no command line, renders each
of its markers)."""

from __future__ import annotations

import ast
import copy
import importlib.util
import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from bco import io
from bco.envs import EnvSpec
from bco.settings import DemosSettings
from bco.stages.demos import record_demos
from bco.stages.explore import ExploreSettings, explore

from .conftest import CARTPOLE_EXPERT, REPO
from .test_dvc import STUDY, TINY

SCRIPTS = sorted((REPO / "scripts").glob("*.py"))
COMMAND_LINE = [p for p in SCRIPTS if p.name != "docs_hooks.py"]


def _run(script: str, *args: str, cwd: Path = REPO) -> str:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        [sys.executable, str(REPO / "scripts" / script), *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    return done.stdout


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    """A tiny CartPole project (params, the expert) whose demos, exploration and inverse model
    exist, made in-process by the cores and the `bco fit-inverse-model` command."""
    from bco.cli import main

    root = tmp_path_factory.mktemp("scripts")
    params = {"domains": copy.deepcopy(TINY), "bco_alpha": {"alphas": [0.01]}}
    (root / "paper").mkdir()
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    (root / "paper" / "params.yaml").write_text(yaml.safe_dump(STUDY))
    shutil.copytree(CARTPOLE_EXPERT, root / "data" / "experts" / "cartpole")
    folder = root / "data" / "cartpole"
    expert = io.read_model(CARTPOLE_EXPERT / "policy.safetensors", role="expert")
    demos, actions = record_demos(expert, DemosSettings(episodes=2, seed=1, max_transitions=100))
    io.write_demos(folder / "demos.parquet", demos)
    io.write_demo_actions(folder / "demo_actions.withheld.parquet", actions)
    exploration = explore(
        EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=400, seed=0)
    )
    io.write_transitions(folder / "exploration.parquet", exploration)
    main(["fit-inverse-model", "--transitions", str(folder / "exploration.parquet"),
          "--hidden", "linear", "--max-epochs", "30"])  # fmt: skip
    assert (folder / "inverse_model.safetensors").is_file()
    return root


def test_every_script_is_exercised_here():
    """A new script comes with its run below (this module's source names it)."""
    source = Path(__file__).read_text()
    assert [p.name for p in SCRIPTS if f'"{p.name}"' not in source] == []


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_no_script_uses_a_private_name_of_bco(script):
    """Scripts are bco's users: its public names only, so they keep working as it changes."""
    tree = ast.parse(script.read_text())
    bound = set()  # names that refer to bco's modules or objects in this script
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "bco":
            for alias in node.names:
                assert not alias.name.startswith("_"), f"{node.module}.{alias.name}"
                bound.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            bound |= {a.asname or a.name for a in node.names if a.name.split(".")[0] == "bco"}
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            private = node.attr.startswith("_") and not node.attr.startswith("__")
            assert not (private and node.value.id in bound), f"{node.value.id}.{node.attr}"


@pytest.mark.parametrize("script", COMMAND_LINE, ids=lambda p: p.name)
def test_help(script):
    out = _run(script.name, "--help")
    assert out.startswith("usage: ") and "--" in out


def test_benchmark_rollouts(project, tmp_path):
    figures = tmp_path / "rollouts.json"
    _run("benchmark_rollouts.py", "--domains", "cartpole", "--seconds", "0.05", "--workers", "1",
         "--json", str(figures), cwd=project)  # fmt: skip
    [row] = json.loads(figures.read_text())
    assert row["domain"] == "cartpole" and row["raw_steps_per_s"] > 0
    assert row["explore_ratio"] > 0 and row["evaluate_ratio"] > 0


def test_benchmark_training(project):
    data, params = str(project / "data"), str(project / "params.yaml")
    out = _run("benchmark_training.py", "--domain", "cartpole", "--threads", "1", "--epochs", "1",
               "--data", data, "--params", params)  # fmt: skip
    assert "cartpole: 1 thread(s)" in out and "s/epoch" in out


def test_benchmark_blas_threads(project):
    out = _run("benchmark_blas_threads.py", "--domains", "cartpole", "--repeats", "1", cwd=project)
    assert [line.split()[:2] for line in out.splitlines()[1:]] == [
        ["cartpole", "infer"], ["cartpole", "coverage"]
    ]  # fmt: skip


def test_benchmark_adversarial(project, tmp_path):
    figures = tmp_path / "adversarial.json"
    _run("benchmark_adversarial.py", "--domains", "cartpole", "--timesteps", "128",
         "--raw-steps", "500", "--demos", "2", "--data", str(project / "data"),
         "--params", str(project / "params.yaml"), "--json", str(figures))  # fmt: skip
    [row] = json.loads(figures.read_text())
    assert row["steps_per_s"] > 0 and row["speedup"] == 1.0


def test_compare_sweeps():
    sweep = str(REPO / "data" / "sweeps" / "cartpole.json")
    out = _run("compare_sweeps.py", sweep, sweep)
    assert "|" in out and "bco0" in out.lower().replace("(", "").replace(")", "")


def test_rekey_sweep_cells_lists_the_stored_versions():
    out = _run("rekey_sweep_cells.py")
    stored = len(list((REPO / "data" / "sweeps" / "cells").glob("*/*.json")))
    assert sum(int(line.split()[1]) for line in out.splitlines()) == stored


def test_stage_times_reads_a_stamped_log(tmp_path):
    log = tmp_path / "repro.log"
    stamp = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "stage_times.py"), "--stamp"],
        input="Running stage 'explore@cartpole':\nRunning stage 'evaluate@cartpole':\ndone\n",
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    log.write_text(stamp.stdout)
    figures = tmp_path / "times.json"
    _run("stage_times.py", "--log", str(log), "--json", str(figures))
    rows = json.loads(figures.read_text())["stages"]
    assert [r["stage"] for r in rows] == ["explore@cartpole", "evaluate@cartpole"]


def test_stage_times_runs_and_times_a_command(tmp_path):
    """--run: each "Running stage" line starts a stage; the whole run's CPU is measured."""
    busy = ("import time\nprint(\"Running stage 'a':\", flush=True)\nt = time.process_time()\n"
            "while time.process_time() - t < 0.3: pass\nprint(\"Running stage 'b':\")")  # fmt: skip
    figures = tmp_path / "times.json"
    command = f"{sys.executable} -c {shlex.quote(busy)}"
    _run("stage_times.py", "--run", command, "--json", str(figures))
    done = json.loads(figures.read_text())
    assert [r["stage"] for r in done["stages"]] == ["a", "b"]
    assert done["stages"][0]["seconds"] >= 0.2 and done["run"]["cpu_seconds"] >= 0.3
    a, b = done["stages"]  # not dvc itself: each row says when it ran (no outputs: to the next)
    assert a["from"] <= a["to"] == b["from"] <= b["to"] <= done["run"]["wall_seconds"]
    assert 0 < done["run"]["cpu_utilization"] <= 1.5


def test_test_margins_measures_a_claim(tmp_path):
    out = tmp_path / "margins.json"
    _run("test_margins.py", "--seeds", "1", "--claims", "weighted_labels", "--out", str(out))
    [(_capability, entry)] = json.loads(out.read_text())["weighted_labels"].items()
    assert entry["seeds"] == 1 and len(entry["per_seed"]) == 1


def test_exploration_sweeps_runs_a_variant_on_ray(project, tmp_path):
    if shutil.which("unshare") is None or os.geteuid() != 0:
        pytest.skip("needs root for `unshare -n` (Ray's servers on loopback only)")
    _run("exploration_sweeps.py", "--root", str(project), "--domains", "cartpole",
         "--variants", "pink", "--seeds", "1", "--demos", "1", "--out", str(tmp_path))  # fmt: skip
    sweep = json.loads((tmp_path / "pink" / "cartpole.json").read_text())
    assert sweep["domain"] == "cartpole" and len(sweep["runs"]) == 1


def test_exploration_candidates_scores_every_candidate_beside_its_labels(project, tmp_path):
    out = tmp_path / "rows.jsonl"
    said = _run("exploration_candidates.py", "--root", str(project), "--domain", "cartpole",
                "--seeds", "1", "--out", str(out))  # fmt: skip
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["label"] for r in rows][:2] == ["auto", "random"] and len(rows) == 6
    assert all(0 <= r["accuracy"] <= 1 for r in rows)
    assert all(r["demo_distance"] > 0 for r in rows[1:]) and "Spearman" in said


def test_docs_hooks_render_every_marker():
    spec = importlib.util.spec_from_file_location("docs_hooks", REPO / "scripts" / "docs_hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    for marker, expect in {
        "cli": "bco explore", "params": "action_repeat", "study-params": "disc_lr",
        "schemas": "properties", "results": "|",
    }.items():  # fmt: skip
        page = hooks.on_page_markdown(f"# Page\n\n<!-- generated: {marker} -->\n")
        assert "<!-- generated" not in page and expect in page, marker


def test_setup_refuses_an_unknown_installer_before_any_work(tmp_path):
    """setup.sh (make's set-up, run for real by CI) takes BCO_INSTALLER=uv or pip; another
    value is one error line and exit 2, and no venv is made."""
    venv = tmp_path / "venv"
    done = subprocess.run(
        ["bash", str(REPO / "scripts" / "setup.sh"), str(venv)],
        cwd=REPO, env={**os.environ, "BCO_INSTALLER": "conda"}, capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "error: BCO_INSTALLER=conda: use uv (the default) or pip"
    ]
    assert not venv.exists()


def test_stage_times_refuses_to_run_another_checkouts_pipeline(tmp_path):
    """Called by path from another folder, --run would time (and rewrite) the outputs of the
    checkout the script lies in: refused in one line, nothing run."""
    marker = tmp_path / "ran"
    touch = f"open({str(marker)!r}, 'w')"
    command = f"{sys.executable} -c {shlex.quote(touch)}"
    done = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "stage_times.py"), "--run", command],
        cwd=tmp_path, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 2 and "outside it" in done.stderr.splitlines()[-1]
    assert not marker.exists()


def test_stage_times_compares_two_runs(tmp_path):
    """--compare: per domain and per stage, before, after and their ratio, and the whole runs."""
    runs = []
    for name, exploring, wall in (("before", 10.0, 40.0), ("after", 5.0, 30.0)):
        path = tmp_path / f"{name}.json"
        stages = [{"stage": "check-params", "seconds": 2.0},
                  {"stage": "explore@cartpole", "seconds": exploring},
                  {"stage": "evaluate@cartpole", "seconds": 4.0}]  # fmt: skip
        run = {"wall_seconds": wall, "cpu_seconds": wall * 1.5, "cpu_utilization": 1.5}
        path.write_text(json.dumps({"stages": stages, "run": run}))
        runs.append(str(path))
    said = _run("stage_times.py", "--compare", *runs)
    assert "| cartpole | 14.0 | 9.0 | 0.64 |" in said
    assert "| explore@cartpole | 10.0 | 5.0 | 0.50 |" in said
    assert "| (shared) | 2.0 | 2.0 | 1.00 |" in said
    assert "| wall seconds | 40.0 s | 30.0 s | 0.75 |" in said


def _two_domains() -> str:
    """A dvc.yaml of two domains, slow and quick: each stage's command writes the pid of the
    `dvc` process that runs it to its one output."""
    after = {"demos": "checked", "explore": "demos", "bc": "demos", "bco-alpha": "explore"}
    out = {"demos": "demos", "explore": "explore", "bc": "bc", "bco-alpha": "alpha"}
    stages: dict = {"check-params": {"cmd": "echo $PPID > checked", "outs": ["checked"]}}
    for name, dep in after.items():
        dep_path = dep if dep == "checked" else f"${{item}}.{out[dep]}"
        stages[name] = {"foreach": ["slow", "quick"], "do": {
            "cmd": f"echo $PPID > ${{item}}.{out[name]}",
            "deps": [dep_path], "outs": [f"${{item}}.{out[name]}"]}}  # fmt: skip
    return yaml.safe_dump({"stages": stages}, sort_keys=False)


def _repro_sh(folder: Path, *args: str, status: int = 0) -> subprocess.CompletedProcess:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        ["bash", str(REPO / "scripts" / "repro.sh"), *args],
        cwd=folder, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == status, done.stdout[-2000:] + done.stderr[-3000:]
    return done


def test_repro_runs_every_stage_once_in_two_processes_side_by_side(tmp_path):
    """make repro's repro.sh: the apart domain's stages in one `dvc repro`, every other
    domain's in another, after the params check and the apart domain's demos;
    then a plain `dvc repro` finds nothing left. Each stage's command writes the pid of the
    `dvc` process that ran it."""
    (tmp_path / "dvc.yaml").write_text(_two_domains())
    subprocess.run(
        [sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=tmp_path, check=True
    )
    assert _repro_sh(tmp_path, "--plan", "slow").stdout.splitlines() == [
        "alone: check-params demos@slow",
        "apart: explore@slow bc@slow bco-alpha@slow",
        "beside: *@quick",
        "last: dvc repro",
    ]
    # The apart domain's stages named after it (bc needs its demos only) run beside the others.
    assert _repro_sh(tmp_path, "--plan", "slow", "bc").stdout.splitlines()[1:3] == [
        "apart: explore@slow bco-alpha@slow",
        "beside: *@quick bc@slow",
    ]
    _repro_sh(tmp_path, "slow", "bc")
    pid = {p.name: p.read_text().strip() for p in tmp_path.glob("*") if p.is_file()}
    alone = {pid["checked"], pid["slow.demos"]}
    apart = {pid[f"slow.{s}"] for s in ("explore", "alpha")}
    beside = {pid[f"quick.{s}"] for s in ("demos", "explore", "bc", "alpha")} | {pid["slow.bc"]}
    assert len(alone) == len(apart) == len(beside) == 1 and len(alone | apart | beside) == 3
    status = subprocess.run(
        [sys.executable, "-m", "dvc", "status"], cwd=tmp_path, capture_output=True, text=True
    )
    assert "up to date" in status.stdout, status.stdout
    # No domain apart: one plain `dvc repro`, every stage in one process.
    assert _repro_sh(tmp_path, "--plan", "").stdout.splitlines() == ["last: dvc repro"]
    # A stage the apart domain does not have: one error line, exit 2.
    unknown = _repro_sh(tmp_path, "slow", "evaluate-bc", status=2)
    assert unknown.stderr.startswith("error: no stage evaluate-bc@slow in dvc.yaml")
    assert len(unknown.stderr.splitlines()) == 1
    # A mistyped option: one error line, exit 2, nothing run.
    bad = _repro_sh(tmp_path, "--plna", status=2)
    assert len(bad.stderr.splitlines()) == 1
    assert bad.stderr.startswith("error: unknown option --plna")
