"""Shared fixtures: a small CartPole BCO(0) run built once per test session from the core
functions and the committed expert."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest
import torch  # noqa: F401  (loaded before the limits below, so that they reach it too)

from bco import io
from bco.envs import EnvSpec
from bco.models import Architecture, TrainConfig
from bco.settings import (
    BcoAlphaSettings,
    DemosSettings,
    EvaluateSettings,
    InverseModelSettings,
    PolicySettings,
)
from bco.stages.demos import record_demos
from bco.stages.explore import ExploreSettings, explore
from bco.threads import limit_worker_threads

# The tests call the cores as the `bco` command runs them: on its fixed thread counts.
limit_worker_threads()

REPO = Path(__file__).resolve().parents[1]

RUN_FIRST = (
    "test_dvc.py::test_repro_and_selective_rerun",
    "test_sweep_ray.py",
    "test_dvc_imported.py",
    "test_own_env.py",
    "test_sweep.py",  # the whole module: its tests share a module fixture
    "test_share.py",
    "test_adversarial.py",
)
"""The suite's longest tests (`pytest --durations`), which start first: pytest-xdist's workers
then share the short ones around them instead of one waiting on a long one at the end. Order
only: a name that matches nothing just loses its place."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    def rank(item: pytest.Item) -> int:
        return next((i for i, n in enumerate(RUN_FIRST) if n in item.nodeid), len(RUN_FIRST))

    items.sort(key=rank)  # stable: every other test keeps its order


CARTPOLE_EXPERT = REPO / "data" / "experts" / "cartpole"
FAST_TRAIN = TrainConfig(
    learning_rate=1e-2, batch_size=64, max_epochs=200, patience=10, val_fraction=0.3
)
LINEAR = Architecture(())
FAST_POLICY = PolicySettings(hidden="linear", lr=1e-2, batch_size=64, max_epochs=200, patience=10)
"""FAST_TRAIN and LINEAR as a policy section."""


def bco_alpha_run(policy: PolicySettings = FAST_POLICY, **loop: object):
    """BCO(alpha) settings for the tests: a short loop, FAST_POLICY, refits at lr 1e-2."""
    from bco.stages.bco_alpha import BcoAlphaRun

    return BcoAlphaRun(
        loop=BcoAlphaSettings(**{"max_iterations": 50, "patience": 10, **loop}),
        final=EvaluateSettings(),
        policy=policy,
        inverse_model=InverseModelSettings(lr=1e-2, batch_size=64),
    )


@dataclass
class CartPoleRun:
    folder: Path
    exploration: Path
    demos: Path
    withheld: Path
    expert_summary: Path


@pytest.fixture(scope="session")
def cartpole_run(tmp_path_factory) -> CartPoleRun:
    folder = tmp_path_factory.mktemp("cartpole")
    expert = io.read_model(CARTPOLE_EXPERT / "policy.safetensors", role="expert")
    demos, actions = record_demos(expert, DemosSettings(episodes=3, seed=100, max_transitions=200))
    run = CartPoleRun(
        folder=folder,
        exploration=folder / "exploration.parquet",
        demos=folder / "demos.parquet",
        withheld=folder / "demo_actions.withheld.parquet",
        expert_summary=CARTPOLE_EXPERT / "expert.json",
    )
    io.write_demos(run.demos, demos)
    io.write_demo_actions(run.withheld, actions)
    io.write_transitions(
        run.exploration,
        explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=1000, seed=0)),
    )
    return run


@dataclass
class CliResult:
    code: int
    out: str
    err: str


@pytest.fixture
def cli(capsys):
    """Run `bco ARGS...` in-process, as the console script does; return exit code and output."""
    from bco.cli import main

    def run(*args: str) -> CliResult:
        capsys.readouterr()
        code = 0
        try:
            main(list(args))
        except SystemExit as exc:
            code = int(exc.code or 0)
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return run
