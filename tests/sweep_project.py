"""A tiny sweep project (CartPole, two seeds, eight cells) for the sweep tests, and the same
cells run serially in-process as the reference a Ray sweep must equal."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path
from typing import Any

import yaml

from bco import io
from bco.io import config
from bco.io import sweeps as sweep_io
from bco.settings import DemosSettings
from bco.stages.demos import record_demos
from bco.sweeps import cells, grid

from .conftest import CARTPOLE_EXPERT
from .test_dvc import STUDY, TINY

GRID = {"bco0": [1, 2], "bc": [2], "bco_alpha": [1]}
CELLS = 2 * 2 + 2 + 2  # seeds x (bco0 demo counts + bc + bco_alpha at one alpha)
VOLATILE = ("seconds", "attempts", "node")  # how a cell ran, not what it computed


SLOW_EPOCHS = 4000
"""The `slow` domain's BC cells train this many epochs: seconds, where a cartpole cell takes
a tenth of one, so a Ctrl-C sent once the first cell is stored lands before the sweep ends."""


def make_project(root: Path, *, broken: bool = False, slow: bool = False) -> Path:
    """params.yaml, paper/params.yaml with a sweep, demos and expert summaries under root.
    `broken` adds a domain whose explorer runs another CartPole variant (env kwargs) than
    its demos were recorded in: its BCO(0) cells must fail, one line each. `slow` adds a
    domain of BC cells that take seconds each (`SLOW_EPOCHS`)."""
    domains = {"cartpole": copy.deepcopy(TINY["cartpole"])}
    domains["cartpole"]["demos"]["episodes"] = 2
    sweep: dict[str, Any] = {"seeds": 2, "domains": {"cartpole": GRID}}
    if broken:
        domains["broken"] = {**copy.deepcopy(TINY["cartpole"]),
                             "env_kwargs": {"sutton_barto_reward": True}}  # fmt: skip
        sweep["domains"]["broken"] = {"bco0": [1]}
    if slow:
        domains["slow"] = copy.deepcopy(domains["cartpole"])
        domains["slow"]["policy"].update(max_epochs=SLOW_EPOCHS, patience=SLOW_EPOCHS)
        sweep["domains"]["slow"] = {"bc": [2]}
    params = {"bco_alpha": {"alphas": [0.01]}, "domains": domains}
    study = {**copy.deepcopy(STUDY), "sweep": sweep}
    (root / "paper").mkdir(parents=True, exist_ok=True)
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    (root / "paper" / "params.yaml").write_text(yaml.safe_dump(study))
    expert = io.read_model(CARTPOLE_EXPERT / "policy.safetensors", role="expert")
    demos, actions = record_demos(expert, DemosSettings(episodes=2, seed=1, max_transitions=100))
    for domain in domains:
        folder = root / "data" / domain
        folder.mkdir(parents=True, exist_ok=True)
        io.write_demos(folder / "demos.parquet", demos)
        io.write_demo_actions(folder / "demo_actions.withheld.parquet", actions)
        (root / "data" / "experts" / domain).mkdir(parents=True, exist_ok=True)
        shutil.copy(CARTPOLE_EXPERT / "expert.json", root / "data" / "experts" / domain)
    return root


def plans_and_inputs(
    root: Path, code: str = "test"
) -> tuple[list[grid.CellPlan], dict[str, cells.DomainInputs]]:
    """The project's cells, as `bco sweep` plans them, and every domain's inputs."""
    params = config.check_params(root / "params.yaml")
    study = config.check_study(root / "paper" / "params.yaml", params)
    assert study.sweep is not None
    inputs, digests = {}, {}
    for d in study.sweep.domains:
        demos, actions, reference, hashes = sweep_io.read_domain_inputs(root / "data", d)
        inputs[d], digests[d] = cells.DomainInputs(demos, actions, reference), grid.digest(hashes)
    return grid.expand(params, study, inputs=digests, code=code), inputs


def computed(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if k not in VOLATILE}


def serial_rows(
    plans: list[grid.CellPlan], inputs: dict[str, cells.DomainInputs]
) -> dict[str, dict[str, Any]]:
    """Every cell run one after the other in this process: what a sweep must reproduce."""
    pre: dict[str, cells.PreDemo] = {}
    out = {}
    for plan in plans:
        shared = None
        if plan.pre_demo_key is not None:
            if plan.pre_demo_key not in pre:
                pre[plan.pre_demo_key] = cells.pre_demo(plan.settings, inputs[plan.cell.domain])
            shared = pre[plan.pre_demo_key]
        row = cells.run_cell(plan, inputs[plan.cell.domain], shared, io.model_sha256)
        out[plan.key] = computed(row)
    return out
