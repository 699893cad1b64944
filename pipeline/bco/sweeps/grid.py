"""A sweep's cells: the grid of paper/params.yaml's `sweep:` block expanded into one cell per
(domain, method, demo count, alpha, seed), each with exactly the settings its run reads and a
key that changes when any of them, the domain's input files or the code that runs it change."""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import asdict, dataclass
from typing import Any

from bco import methods
from bco.errors import BcoError
from bco.methods import PRE_DEMO_SECTIONS
from bco.models import FORM_DIRECT, LR_CONSTANT, PRIOR_UNIFORM
from bco.params_files import Params, StudyParams
from bco.settings import EXPLORE_FIXED

BCO0, BC, BCO_ALPHA = methods.BCO0.name, methods.BC.name, methods.BCO_ALPHA.name
ADVERSARIAL = tuple(methods.ADVERSARIAL)

SEED_KEYS: dict[str, tuple[str, ...]] = {n: m.seed_params for n, m in methods.SWEPT.items()}
"""What a cell's seed sets, as the pipeline's stages read them: seed 0 is the pipeline's run."""

SECTIONS: dict[str, tuple[str, ...]] = {n: m.sections for n, m in methods.SWEPT.items()}
"""The params sections each method's run reads (and so its key covers)."""


@dataclass(frozen=True)
class Cell:
    """One run of a method: a point of the grid."""

    domain: str
    method: str
    demos: int
    seed: int
    alpha: float | None = None

    @property
    def label(self) -> str:
        alpha = f" alpha={self.alpha:g}" if self.alpha is not None else ""
        return f"{self.domain} {self.method}{alpha} demos={self.demos} seed={self.seed}"


@dataclass(frozen=True)
class CellPlan:
    """A cell with the settings its run reads and the key it is stored under."""

    cell: Cell
    settings: dict[str, Any]
    key: str
    pre_demo_key: str | None
    """Key of the pre-demonstration work it shares with other cells (BCO(0), BCO(alpha))."""
    code: str = ""
    """The code version in its key."""


def digest(value: Any) -> str:
    """sha256 of a JSON value written canonically (sorted keys, no spaces)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def domain_settings(params: Params, study: StudyParams, domain: str) -> dict[str, Any]:
    """Every section a cell of `domain` may read, from the validated params files."""
    d = params.domains[domain]
    out = d.model_dump(exclude={"expert", "demos"})
    out["generator"] = copy.deepcopy(d.expert.hyperparams)
    adversarial = study.adversarial.domains.get(domain)
    out["adversarial"] = adversarial.model_dump() if adversarial is not None else None
    return out


def cell_settings(base: dict[str, Any], cell: Cell) -> dict[str, Any]:
    """The sections `cell.method` reads, with the cell's seed and demo count (and alpha) set."""
    out: dict[str, Any] = {"env_id": base["env_id"], "env_kwargs": base["env_kwargs"]}
    for section in SECTIONS[cell.method]:
        out[section] = copy.deepcopy(base[section])
    for dotted in SEED_KEYS[cell.method]:
        section, key = dotted.split(".")
        out[section][key] = cell.seed
    out["demos_used"] = cell.demos
    if cell.alpha is not None:
        out["alpha"] = cell.alpha
    _leave_out_unused_options(out, cell.method)
    return out


def _leave_out_unused_options(settings: dict[str, Any], method: str) -> None:
    """Remove options that do not change what the cell computes, so changing them reruns no
    cell: the drop fraction of a cloning that drops nothing, and the inferred labels' weighting
    where no labels are inferred (BC clones the true actions). A BCO(alpha) cell runs at its
    own alpha, not at the tool's `bco_alpha.alpha`. A fixed exploration strategy, what every
    exploration ran before `strategy` existed, is left out with its probes' settings; a constant
    learning rate, what every training ran before `lr_schedule` existed, too, and the direct
    inverse model, the only one before `form`, and its uniform prior, the only one before
    `prior`: so those cells keep their keys."""
    if settings.get("bco_alpha") is not None:
        settings["bco_alpha"].pop("alpha", None)
    explore = settings.get("explore")
    if explore is not None and explore.get("strategy") == EXPLORE_FIXED:
        del explore["strategy"], explore["probe_share"], explore["probe_episodes"]
    for section in ("inverse_model", "policy"):
        trained = settings.get(section)
        if trained is not None and trained.get("lr_schedule") == LR_CONSTANT:
            del trained["lr_schedule"]
    inverse_model = settings.get("inverse_model")
    if inverse_model is not None:
        if inverse_model.get("form") == FORM_DIRECT:
            del inverse_model["form"]
        if inverse_model.get("prior") == PRIOR_UNIFORM:
            del inverse_model["prior"]
    policy = settings.get("policy")
    if policy is not None:
        if method not in (BCO0, BCO_ALPHA):
            policy.pop("weighting", None)
        if policy.get("weighting") != "drop":
            policy.pop("drop_fraction", None)


def expand(
    params: Params,
    study: StudyParams,
    *,
    inputs: dict[str, str],
    code: str,
    adversarial_code: str | None = None,
    domains: list[str] | None = None,
    methods: list[str] | None = None,
    seeds: int | None = None,
) -> list[CellPlan]:
    """The sweep's cells in a fixed order; `inputs` maps each domain to the digest of its input
    files (demos, withheld actions, expert summary), `code` is the code version, and
    `adversarial_code` (default `code`) that of GAIL, GAIfO and FEM cells, which run modules
    the other cells never import."""
    sweep = study.sweep
    if sweep is None:
        raise BcoError("the study params have no `sweep:` block (see paper/params.yaml)")
    for name in domains or []:
        if name not in sweep.domains:
            raise BcoError(f"--domains: {name!r} is not swept; choose from {sorted(sweep.domains)}")
    plans = []
    for domain, grid in sweep.domains.items():
        if domains and domain not in domains:
            continue
        base = domain_settings(params, study, domain)
        domain_seeds = seeds if seeds is not None else sweep.domain_seeds.get(domain, sweep.seeds)
        for method, counts in grid.items():
            if methods and method not in methods:
                continue
            alphas = [None]
            if method == BCO_ALPHA:
                alphas = sweep.domain_alphas.get(domain, params.bco_alpha.alphas)
            for alpha in alphas:
                for demos in counts:
                    for seed in range(domain_seeds):
                        cell = Cell(domain, method, demos, seed, alpha)
                        version = code
                        if method in ADVERSARIAL and adversarial_code is not None:
                            version = adversarial_code
                        plans.append(plan_cell(cell, base, inputs[domain], version))
    return plans


def plan_cell(cell: Cell, base: dict[str, Any], inputs: str, code: str) -> CellPlan:
    settings = cell_settings(base, cell)
    key = digest({"cell": asdict(cell), "settings": settings, "inputs": inputs, "code": code})
    pre = None
    if cell.method in (BCO0, BCO_ALPHA):
        shared = {s: settings[s] for s in ("env_id", "env_kwargs", *PRE_DEMO_SECTIONS)}
        if "strategy" in settings["explore"]:  # an auto exploration reads the cell's demos
            shared["demos_used"] = settings["demos_used"]
        pre = digest({"pre_demo": shared, "code": code})
    return CellPlan(cell, settings, key, pre, code)
