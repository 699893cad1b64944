"""Every stage is a usable command: help, defaults from the settings, printed output paths."""

from __future__ import annotations

from typing import Any

import pytest
import typer

from bco import io
from bco.cli import app

from .conftest import REPO

COMMANDS = [
    "explore",
    "demos",
    "fit-inverse-model",
    "infer-demo-actions",
    "score-inference",
    "behavioral-clone",
    "evaluate",
    "bco-alpha",
    "bc",
    "report",
    "compare",
    "imitate",
    "audit",
    "export",
    "demos import",
    "expert train",
    "check-params",
    "generate-dvc",
    "sweep",
]


def _command(path: str) -> Any:
    """The click command behind `bco PATH` (typer vendors its own click: no isinstance)."""
    command = typer.main.get_command(app)
    for name in path.split():
        command = command.commands[name]
    return command


def _options(command: Any) -> list[Any]:
    return [p for p in command.params if p.param_type_name == "option"]


def test_every_command_is_registered():
    group = typer.main.get_command(app)
    assert {c.split()[0] for c in COMMANDS} == set(group.commands)


def test_help_lists_the_commands_in_pipeline_order(cli):
    """Every command has its place in COMMAND_ORDER, and `bco --help` lists them so: the
    stages from explore to evaluate in a row, before the baselines and the analysis."""
    from bco.cli.app import COMMAND_ORDER

    assert set(COMMAND_ORDER) == set(typer.main.get_command(app).commands)
    listed = [
        line.split()[0]
        for line in cli("--help").out.split("Commands:")[1].splitlines()[1:]
        if line.startswith("  ") and not line.startswith("   ")
    ]
    assert listed == list(COMMAND_ORDER)
    stages = ["explore", "fit-inverse-model", "infer-demo-actions", "behavioral-clone", "evaluate"]
    assert listed[listed.index("explore") :][:5] == stages


@pytest.mark.parametrize("command", COMMANDS)
def test_help_documents_every_option(cli, command, monkeypatch):
    monkeypatch.setenv("COLUMNS", "250")  # wide enough that no option name is wrapped
    r = cli(*command.split(), "--help")
    assert r.code == 0 and r.err == ""
    assert f"Usage: bco {command}" in " ".join(r.out.split())
    help_text = " ".join(r.out.split())
    options = _options(_command(command))
    assert options, command
    for option in options:
        assert option.help, f"{command} {option.opts[0]} has no help"
        assert option.opts[0] in help_text, f"{command}: {option.opts[0]} missing from --help"


def test_option_help_is_the_settings_docstring():
    [param] = [p for p in _command("bco-alpha").params if "--eval-episodes" in p.opts]
    assert param.help == "Episodes judging each iteration."


def test_explore_in_an_empty_folder(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = cli("explore", "--steps", "5000", "--strategy", "fixed")
    assert r.code == 0, r.err
    assert "wrote data/cartpole/exploration.parquet" in r.out
    t = io.read_transitions(tmp_path / "data" / "cartpole" / "exploration.parquet")
    assert len(t) == 5000 and t.env.env_id == "CartPole-v1"
    assert sorted(p.name for p in (tmp_path / "data" / "cartpole").iterdir()) == [
        "exploration.parquet"
    ]  # no temporary file left behind


def test_bad_option_value_is_one_line(cli):
    r = cli("explore", "--steps", "-5")
    assert r.code == 2 and r.err == (
        "error: Invalid value for '--steps': Input should be greater than or equal to 1 "
        "(see 'bco explore --help')\n"
    )


def test_version(cli):
    r = cli("--version")
    assert r.code == 0 and r.out.startswith("bco ")


def test_ctrl_c_exits_130_with_one_line(cli, monkeypatch, tmp_path):
    """typer returns Ctrl-C's status instead of raising it outside standalone mode; the
    command line still ends with status 130, 'aborted', and no output file."""
    import bco.stages.explore

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bco.stages.explore, "explore", interrupted)
    r = cli("explore", "--steps", "10", "--strategy", "fixed", "--out", str(tmp_path / "e.parquet"))
    assert r.code == 130 and r.err.strip() == "aborted"
    assert not (tmp_path / "e.parquet").exists()


def test_evaluate_without_a_reference_reports_the_raw_and_random_returns(
    cli, tmp_path, monkeypatch
):
    """Without an expert summary or a demonstrator's return (here: outside the repository, so no
    default summary either), evaluate still reports the raw return, and the random policy's
    return measured on the same start seeds, and says there is nothing to normalise by."""
    import json

    policy = REPO / "data" / "experts" / "cartpole" / "policy.safetensors"
    monkeypatch.chdir(tmp_path)
    out, metrics = tmp_path / "r.parquet", tmp_path / "m.json"
    args = ("--policy", str(policy), "--episodes", "3", "--out", str(out))
    r = cli("evaluate", *args, "--metrics-out", str(metrics))
    assert r.code == 0, r.err
    assert "no expert or demonstrator return to normalise by" in " ".join(r.err.split())
    m = json.loads(metrics.read_text())
    assert m["normalized_score"] is None and m["expert_return"] is None
    assert m["mean_return"] == 500.0  # the committed CartPole expert balances every episode
    assert 8 <= m["random_return"] <= 100  # a random CartPole policy falls within steps


def test_outputs_default_beside_their_inputs(cli, cartpole_run, tmp_path):
    """A path declared beside another lands in that one's folder, as its help says; a path
    given explicitly wins."""
    import shutil

    for source in (cartpole_run.exploration, cartpole_run.demos, cartpole_run.withheld):
        shutil.copy(source, tmp_path / source.name)
    fast = ("--hidden", "linear", "--max-epochs", "5")
    r = cli("fit-inverse-model", "--transitions", str(tmp_path / "exploration.parquet"), *fast)
    assert r.code == 0, r.err
    assert r.out.split() == [
        "wrote",
        str(tmp_path / "inverse_model.safetensors"),
        "wrote",
        str(tmp_path / "metrics" / "inverse_model.json"),
    ]
    r = cli("infer-demo-actions", "--demos", str(tmp_path / "demos.parquet"))
    assert r.code == 0, r.err
    assert r.out.split() == ["wrote", str(tmp_path / "inferred_actions.parquet")]
    elsewhere = tmp_path / "elsewhere.json"
    inferred = tmp_path / "inferred_actions.parquet"
    r = cli("score-inference", "--inferred", str(inferred), "--out", str(elsewhere))
    assert r.code == 0, r.err
    assert r.out.split() == ["wrote", str(elsewhere)]
    help_text = " ".join(cli("score-inference", "--help").out.split())
    assert "[default: beside --inferred, demo_actions.withheld.parquet]" in help_text
