"""Where bco's files live: data/<domain>/ paths and file names, in one place.

The commands' defaults (an output beside its input, a domain's folder from its environment id)
and dvc.yaml follow these names; a stage called with explicit paths is free of them.
"""

from __future__ import annotations

import re
from pathlib import Path

DATA = Path("data")
PARAMS = Path("params.yaml")

EXPLORATION = "exploration.parquet"
DEMOS = "demos.parquet"
WITHHELD_ACTIONS = "demo_actions.withheld.parquet"
INVERSE_MODEL = "inverse_model.safetensors"
INFERRED = "inferred_actions.parquet"
POLICY = "policy.safetensors"
RETURNS = "returns.parquet"
METRICS = "metrics"

EXPERT_POLICY = "policy.safetensors"
EXPERT_SUMMARY = "expert.json"
EXPERT_CHECKPOINT = "checkpoint.safetensors"

# A BCO(alpha) run folder.
ITERATIONS = "iterations.parquet"
POLICY_BEST = "policy_best.safetensors"
POLICY_FINAL = "policy_final.safetensors"
INVERSE_MODEL_FINAL = "inverse_model_final.safetensors"


def domain_slug(env_id: str) -> str:
    """Folder name for an environment's artifacts, safe on every OS: 'CartPole-v1' -> 'cartpole',
    'ALE/Pong-v5' -> 'pong', 'myenvs.point:Point-v0' -> 'point'."""
    name = re.sub(r"-v\d+$", "", re.split(r"[/:]", env_id)[-1]).lower()
    name = re.sub(r"[^a-z0-9_.-]+", "_", name).strip("._") or "env"
    return f"{name}_env" if name.split(".")[0] in _RESERVED_ON_WINDOWS else name


_RESERVED_ON_WINDOWS = {
    "con",
    "prn",
    "aux",
    "nul",
    *(f"{d}{i}" for d in ("com", "lpt") for i in range(10)),
}


def domain_folder(env_id: str, data: Path = DATA) -> Path:
    return data / domain_slug(env_id)


def expert_folder(domain: str, data: Path = DATA) -> Path:
    return data / "experts" / domain


def expert_policy(env_id: str, data: Path = DATA) -> Path:
    return expert_folder(domain_slug(env_id), data) / EXPERT_POLICY


def expert_summary(env_id: str, data: Path = DATA) -> Path:
    return expert_folder(domain_slug(env_id), data) / EXPERT_SUMMARY


def metrics_file(folder: Path, name: str) -> Path:
    """data/<domain>/metrics/<name>.json for a domain folder."""
    return folder / METRICS / f"{name}.json"


def curve_file(metrics: Path) -> Path:
    """The learning curve written beside an adversarial run's metrics."""
    return metrics.with_suffix(".curve.json")


def iterations_plot_file(metrics: Path) -> Path:
    """BCO(alpha)'s iteration table for DVC plots, beside the run's metrics."""
    return metrics.with_suffix(".iterations.json")


def bco_alpha_label(alpha: float, demos: int) -> str:
    return f"a{alpha:g}-d{demos}"


def bco_alpha_run(folder: Path, alpha: float, demos: int) -> Path:
    return folder / "bco_alpha" / bco_alpha_label(alpha, demos)


def bco_alpha_metrics(folder: Path, alpha: float, demos: int) -> Path:
    return folder / METRICS / "bco_alpha" / f"{bco_alpha_label(alpha, demos)}.json"


def iteration_audit(run: Path, iteration: int) -> Path:
    """The audit file of one BCO(alpha) iteration inside its run folder."""
    return run / "inferred" / f"iteration-{iteration:03d}.parquet"


def method_policy(folder: Path, method: str) -> Path:
    """A baseline's policy: data/<domain>/<method>/policy.safetensors."""
    return folder / method / POLICY


def audit_report(inferred: Path) -> Path:
    """Where `bco audit` writes its report: audits/<the file's path below data/>.json."""
    relative = inferred.with_suffix("")
    if relative.parts and relative.parts[0] == DATA.name:
        relative = Path(*relative.parts[1:])
    return Path("audits") / relative.with_suffix(".json")
