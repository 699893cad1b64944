"""The generated dvc.yaml files: committed copies current, every value read from where it is
written (a domain's block or `defaults:`), each method given its own flags only."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from bco import pipelines
from bco.errors import BcoError
from bco.io import config

from .conftest import REPO
from .test_dvc import STUDY, TINY, write_project


def _texts(params: dict, study: dict) -> dict[str, str]:
    return pipelines.generated(params, study, config.read_template())


def _stage_commands(folder) -> dict[str, str]:
    """Every stage's command as DVC resolves it, by stage address."""
    from dvc.repo import Repo

    repo = Repo.init(folder, no_scm=True, force=True)
    out = {}
    for stage in repo.index.stages:
        file = Path(stage.path).relative_to(folder).as_posix()
        out[stage.name if file == "dvc.yaml" else f"{file}:{stage.name}"] = stage.cmd
    return out


def test_committed_pipelines_are_the_generated_ones():
    params = config.load_params(REPO / "params.yaml")
    study = config.load_study(REPO / "paper" / "params.yaml")
    for name, text in _texts(params, study).items():
        assert (REPO / name).read_text() == text, f"{name} is stale: run `bco generate-dvc`"


def test_committed_domains_inherit_their_defaults():
    params = config.load_params(REPO / "params.yaml")
    merged = config.merged_domains(params)
    # Written once in defaults, used by all four domains.
    assert {d["policy"]["val_fraction"] for d in merged.values()} == {0.3}
    assert "val_fraction" not in params["domains"]["ant"]["inverse_model"]
    # Overridden where a domain differs: Reacher's inverse model sees only the arm's features.
    assert merged["reacher"]["inverse_model"]["agent_features"] == "0-3,6-7"
    assert merged["ant"]["inverse_model"]["agent_features"] == "all"


def test_values_come_from_the_domain_or_its_defaults(tmp_path):
    params = {
        "defaults": {"inverse_model": {"lr": 0.05, "seed": 7}, "bco_alpha": {"judge": "fresh"}},
        "domains": copy.deepcopy(TINY),
        "bco_alpha": {"alphas": [0.01]},
    }
    for key in ("lr", "seed"):
        del params["domains"]["cartpole"]["inverse_model"][key]
    del params["domains"]["cartpole"]["bco_alpha"]["judge"]
    params["domains"]["cartpole"]["policy"]["lr"] = 0.03  # the domain's own value
    params["domains"]["cartpole"]["policy"]["weighting"] = "confidence"
    write_project(tmp_path, params)
    cmds = _stage_commands(tmp_path)
    fit = cmds["fit-inverse-model@cartpole"]
    assert "--lr 0.05 " in fit and "--seed 7 " in fit and "--std-head fixed" in fit
    clone = cmds["behavioral-clone@cartpole"]
    assert "--lr 0.03 " in clone and "--weighting confidence --drop-fraction 0.1" in clone
    assert "--weighting" not in cmds["bc@cartpole"]  # BC clones the true actions
    assert "--judge fresh " in cmds["bco-alpha@cartpole"]
    assert "--judge fresh " in cmds["paper/dvc.yaml:bco-alpha-cartpole@0.01-1"]
    # The study's adversarial stages live in paper/dvc.yaml with their own flags only.
    gail, fem = cmds["paper/dvc.yaml:gail@cartpole"], cmds["paper/dvc.yaml:fem@cartpole"]
    assert "--disc-lr 0.001" in gail and "--fem-decay" not in gail
    assert "--fem-decay 0.9" in fem and "--disc-" not in fem
    assert "--true-actions" not in cmds["paper/dvc.yaml:gaifo@cartpole"]  # state-only
    assert not any(m in name for name in cmds for m in ("gail", "fem") if ":" not in name)


def test_a_stale_pipeline_is_refused_with_one_line(tmp_path):
    write_project(tmp_path, {"domains": TINY, "bco_alpha": {"alphas": [0.01]}})
    check = [sys.executable, "-m", "bco", "generate-dvc", "--root", str(tmp_path), "--check"]
    assert subprocess.run(check, capture_output=True, text=True).returncode == 0
    # A key moved from the domain to defaults: dvc.yaml still reads the domain's key.
    params = yaml.safe_load((tmp_path / "params.yaml").read_text())
    params["defaults"] = {"explore": {"seed": params["domains"]["cartpole"]["explore"].pop("seed")}}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    r = subprocess.run(check, capture_output=True, text=True)
    assert r.returncode != 0
    assert r.stderr.strip().splitlines() == [
        "error: dvc.yaml out of date with the params files: run `bco generate-dvc`"
    ]


def test_a_value_missing_from_domain_and_defaults_names_both():
    params = {"domains": copy.deepcopy(TINY), "bco_alpha": {"alphas": [0.01]}}
    del params["domains"]["cartpole"]["demos"]["used"]  # read by name: it has to be written
    with pytest.raises(BcoError, match=r"neither domains\.cartpole\.demos\.used nor defaults"):
        pipelines.tool_pipeline(params, config.read_template())


def test_a_setting_no_params_file_writes_runs_at_its_default():
    """A params file written before a setting existed keeps its dvc.yaml: the flag is left out
    and the command runs the model's default. Where another domain writes it, a domain without
    it gets the default as a value."""
    domains = copy.deepcopy(TINY)
    params = {"domains": domains, "bco_alpha": {"alphas": [0.01]}}
    text = pipelines.tool_pipeline(params, config.read_template())
    assert "--action-repeat" not in text and "--seed ${item.explore.seed}" in text
    domains["other"] = copy.deepcopy(domains["cartpole"])
    domains["other"]["explore"]["action_repeat"] = 4
    stage = yaml.safe_load(pipelines.tool_pipeline(params, config.read_template()))
    explore = stage["stages"]["explore"]
    assert "--action-repeat ${item.explore.action_repeat}" in explore["do"]["cmd"]
    assert explore["foreach"]["cartpole"]["explore"]["action_repeat"] == 1
    assert explore["foreach"]["other"]["explore"]["action_repeat"] == (
        "${domains.other.explore.action_repeat}"
    )


def test_a_bad_default_is_named_under_defaults(tmp_path):
    params = {
        "defaults": {"policy": {"lr": -1.0}},
        "domains": copy.deepcopy(TINY),
        "bco_alpha": {"alphas": [0.01]},
    }
    del params["domains"]["cartpole"]["policy"]["lr"]
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    with pytest.raises(BcoError) as refused:
        config.check_params(tmp_path / "params.yaml")
    # Named once, where it is written, not once per domain that inherits it.
    assert str(refused.value).endswith(
        "params.yaml: defaults.policy.lr: Input should be greater than 0"
    )
    params["defaults"] = {"polcy": {"lr": 0.1}}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    with pytest.raises(BcoError, match=r"defaults\.polcy: unknown key"):
        config.check_params(tmp_path / "params.yaml")


def test_study_domains_must_be_tool_domains(tmp_path):
    (tmp_path / "params.yaml").write_text(
        yaml.safe_dump({"domains": TINY, "bco_alpha": {"alphas": []}})
    )
    study = copy.deepcopy(STUDY)
    study["adversarial"]["domains"] = {"pong": {}}
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(study))
    checked = config.check_params(tmp_path / "params.yaml")
    with pytest.raises(BcoError, match=r"adversarial.domains \['pong'\] are not domains"):
        config.check_study(tmp_path / "study.yaml", checked)


def test_an_imported_domain_in_the_repositorys_params(tmp_path):
    """A domain added to params.yaml with a demo file: it inherits `defaults:` but not the
    expert's block, imports instead of recording, runs the audit and BC only where the file has
    actions, and scores against its demonstrator even where its environment's expert summary
    is committed (the stages do not depend on it)."""
    import numpy as np

    from bco.sources import Source

    obs = np.zeros((6, 4))
    np.savez(tmp_path / "rollouts.npz", obs=obs, acts=np.zeros(4, np.int64), indices=[2])
    params = config.load_params(REPO / "params.yaml")
    params["domains"]["pole"] = {
        "env_id": "CartPole-v1",
        "demos": {"source": str(tmp_path / "rollouts.npz"), "used": 2},
    }
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    checked = config.check_params(path)
    assert checked.domains["pole"].expert is None  # defaults.expert is not inherited
    assert checked.domains["pole"].policy.val_fraction == 0.3  # the rest of defaults is
    study = config.load_study(REPO / "paper" / "params.yaml")
    for has_actions in (True, False):
        imported = {"pole": Source(has_actions=has_actions, has_return=True)}
        text = pipelines.generated(params, study, config.read_template(), imported)["dvc.yaml"]
        stages = yaml.safe_load(text)["stages"]
        assert "pole" not in stages["demos"]["foreach"]
        importer = "import-demos" if has_actions else "import-state-demos"
        assert list(stages[importer]["foreach"]) == ["pole"]
        for name in ("score-inference", "bc", "evaluate-bc"):
            assert ("pole" in stages[name]["foreach"]) is has_actions
        evaluate = stages["evaluate"]["foreach"]
        assert evaluate["pole"]["scored"]["args"] == (
            "--against demonstrator --demos data/pole/demos.parquet"
        )
        assert evaluate["cartpole"]["scored"]["file"] == "data/experts/cartpole/expert.json"
        assert stages["bco-alpha"]["foreach"]["pole"]["scored"]["args"] == "--against demonstrator"
    without_return = {"pole": Source(has_actions=False, has_return=False)}
    text = pipelines.generated(params, study, config.read_template(), without_return)["dvc.yaml"]
    assert "pole" not in yaml.safe_load(text)["stages"]["bco-alpha"]["foreach"]


def test_a_command_template_names_each_settings_group_once():
    """pipelines.yaml's `<settings:SLOT>` placeholders name the command's groups: a missing,
    repeated or unknown slot stops the generator, instead of shifting every group after it."""
    from bco import pipelines

    t = {"unwritten": set()}
    good = "bco bco-alpha <settings:alpha> <settings:loop> <settings:final> " \
        "<settings:policy_refits> <settings:inverse_model_refits> <settings:refits> " \
        "<settings:weighting>"  # fmt: skip
    assert "--alpha ${item.bco_alpha.alpha}" in pipelines._command(t, good)
    for bad in (good.replace(" <settings:final>", ""),
                good.replace("<settings:final>", "<settings:loop>"),
                good.replace("<settings:final>", "<settings:finale>")):  # fmt: skip
        with pytest.raises(ValueError, match="do not match its groups"):
            pipelines._command(t, bad)
