"""params.yaml access for the commands that read it directly: `expert train` (a domain's expert
block), `imitate --generator` (a FILE:KEY block of TRPO settings) and `report` (demo counts).
Pipeline stages otherwise get their values as command-line flags from dvc.yaml, so DVC sees
every value in the command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from bco.envs import EnvSpec
from bco.errors import BcoError


def load_params(path: Path | str) -> dict[str, Any]:
    """The params file as a mapping with a 'domains' mapping."""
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
    """One domain's block of the params."""
    domains = params["domains"]
    if name not in domains:
        raise BcoError(f"unknown domain {name!r}; params.yaml defines {sorted(domains)}")
    return domains[name]


def env_spec(domain_params: dict[str, Any]) -> EnvSpec:
    """How to build a domain's environment."""
    return EnvSpec(domain_params["env_id"], dict(domain_params.get("env_kwargs") or {}))


def demos_used(params: dict[str, Any]) -> dict[str, int]:
    """Each domain's demo count (`demos.used`), where the params give one."""
    out: dict[str, int] = {}
    for name, dom in params["domains"].items():
        used = (dom.get("demos") or {}).get("used")
        if used is not None:
            out[name] = int(used)
    return out


def resolve_block(ref: str, option: str = "--generator") -> dict[str, Any]:
    """A mapping from 'FILE:dotted.key' (params.yaml holds the experts' TRPO blocks)."""
    path, _, key = ref.partition(":")
    if not key:
        raise BcoError(
            f"{option} must be FILE:KEY (params.yaml:domains.<d>.expert.hyperparams): {ref!r}"
        )
    node: object = load_params(Path(path))
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise BcoError(f"{path}: no key {key!r} (missing {part!r})")
        node = node[part]
    if not isinstance(node, dict):
        raise BcoError(f"{path}: {key} is not a mapping of TRPO settings")
    return dict(node)
