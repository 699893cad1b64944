"""params.yaml access for the commands that read it directly (experts). Pipeline stages get
their values as command-line flags from dvc.yaml, so DVC sees every value in the command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from bco.envs import EnvSpec
from bco.errors import BcoError


def load_params(path: Path | str) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: params file not found (run from the repository root, or --params)")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise BcoError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("domains"), dict):
        raise BcoError(f"{path}: expected a 'domains' mapping")
    return data


def domain(params: dict[str, Any], name: str) -> dict[str, Any]:
    domains = params["domains"]
    if name not in domains:
        raise BcoError(f"unknown domain {name!r}; params.yaml defines {sorted(domains)}")
    return domains[name]


def env_spec(domain_params: dict[str, Any]) -> EnvSpec:
    return EnvSpec(domain_params["env_id"], dict(domain_params.get("env_kwargs") or {}))
