"""Every stage is a usable command: help, defaults, printed output paths."""

from __future__ import annotations

import pytest

from bco import io

COMMANDS = [
    "explore",
    "demos",
    "fit-inverse-model",
    "infer-demo-actions",
    "score-inference",
    "behavioral-clone",
    "evaluate",
    "improve",
    "bc",
    "report",
    "imitate",
    "audit",
    "export",
    "demos import",
    "expert train",
]


@pytest.mark.parametrize("command", COMMANDS)
def test_help(cli, command):
    r = cli(*command.split(), "--help")
    assert r.code == 0
    assert "Usage" in r.out and len(r.out) > 200


def test_explore_in_an_empty_folder(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = cli("explore", "--steps", "5000")
    assert r.code == 0, r.err
    assert "wrote data/cartpole/exploration.parquet" in r.out
    t = io.read_transitions(tmp_path / "data" / "cartpole" / "exploration.parquet")
    assert len(t) == 5000 and t.env.env_id == "CartPole-v1"
    assert sorted(p.name for p in (tmp_path / "data" / "cartpole").iterdir()) == [
        "exploration.parquet"
    ]  # no temporary file left behind


def test_bad_option_value_is_one_line(cli):
    r = cli("explore", "--steps", "-5")
    assert r.code == 2 and r.err.strip() == "error: --steps must be positive, got -5"


def test_version(cli):
    r = cli("--version")
    assert r.code == 0 and r.out.startswith("bco ")
