"""params.yaml and paper/params.yaml: loading, the `defaults:` block every domain inherits, the
check against their schemas (bco.settings; `bco check-params`), and access for the commands that
read params directly: `expert train` (a domain's expert block), `imitate --generator` (a
FILE:KEY block of TRPO settings), `sweep` and `report` (demo counts).
Pipeline stages otherwise get their values as command-line flags from the generated dvc.yaml
files (bco.pipelines), so DVC sees every value in the command."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from bco import methods
from bco.errors import BcoError, first_problem
from bco.params_files import DomainSettings, Params, StudyParams, SweepParams
from bco.pipelines import TEMPLATE, has_key


class _Twice(yaml.YAMLError):
    """A key written twice in one mapping (PyYAML keeps the last, silently)."""


class _UniqueKeys(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key written twice in one mapping."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                line = key_node.start_mark.line + 1
                raise _Twice(f"{key!r} is written twice in one mapping (line {line})")
            seen.add(key)
        return super().construct_mapping(node, deep)


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.load(path.read_text(), Loader=_UniqueKeys)  # a SafeLoader subclass
    except UnicodeDecodeError:
        raise BcoError(f"{path}: not a text file; expected a YAML params file") from None
    except _Twice as exc:
        raise BcoError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        raise BcoError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None


def _mappings(path: Path, node: dict[str, Any], where: str = "") -> None:
    """`defaults` and every domain are mappings (a scalar there is a mistake, not a value)."""
    if not isinstance(node.get("defaults", {}) or {}, dict):
        raise BcoError(f"{path}: {where}defaults: expected a mapping of sections")
    for name, block in node["domains"].items():
        if block is not None and not isinstance(block, dict):
            raise BcoError(f"{path}: {where}domains.{name}: expected a mapping of sections")


def load_params(path: Path | str, hint: str = "--params") -> dict[str, Any]:
    """The params file as a mapping with a 'domains' mapping; `hint` names the option that
    chooses another file."""
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: params file not found (run from the repository root, or {hint})")
    data = _read_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("domains"), dict):
        raise BcoError(f"{path}: expected a 'domains' mapping")
    _mappings(path, data)
    return data


def with_defaults(defaults: dict[str, Any] | None, block: dict[str, Any] | None) -> dict[str, Any]:
    """`block` over `defaults`, mapping by mapping (a domain's value wins; lists are values)."""
    out = dict(defaults or {})
    for key, value in (block or {}).items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = with_defaults(out[key], value)
        else:
            out[key] = value
    return out


def merged_domains(params: dict[str, Any], tree: str = "") -> dict[str, dict[str, Any]]:
    """Every domain's block with the `defaults:` it inherits filled in; `tree` names a subtree
    that holds its own `defaults` and `domains` (paper/params.yaml's 'adversarial')."""
    node = (params.get(tree) or {}) if tree else params
    defaults = node.get("defaults") or {}
    merged = {name: with_defaults(defaults, block) for name, block in node["domains"].items()}
    for name, block in node["domains"].items():
        if has_key(block, ["demos", "source"]) and not has_key(block, ["expert"]):
            merged[name].pop("expert", None)  # imported demos: no expert to inherit settings for
    return merged


def settings_for(path: Path | str, name: str) -> DomainSettings:
    """One domain's settings from a params file, defaults filled in and checked."""
    domains = merged_domains(load_params(path))
    if name not in domains:
        raise BcoError(f"unknown domain {name!r}; {path} defines {sorted(domains)}")
    try:
        return DomainSettings.model_validate(domains[name])
    except ValidationError as exc:
        raise BcoError(f"{path}: domains.{name}.{first_problem(exc)}") from None


def demos_used(params: dict[str, Any]) -> dict[str, int]:
    """Each domain's demo count (`demos.used`), where the params give one."""
    out: dict[str, int] = {}
    for name, dom in merged_domains(params).items():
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
    loaded = load_params(Path(path), hint=f"{option} FILE:KEY")
    node: object = {**loaded, "domains": merged_domains(loaded)}
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise BcoError(f"{path}: no key {key!r} (missing {part!r})")
        node = node[part]
    if not isinstance(node, dict):
        raise BcoError(f"{path}: {key} is not a mapping of TRPO settings")
    return dict(node)


def check_params(path: Path | str) -> Params:
    """The params file checked against the schema, each domain with its defaults filled in;
    the first problem names its key path (under `defaults` where the value came from there)."""
    data = load_params(path)
    merged = {**data, "domains": merged_domains(data)}
    try:
        return Params.model_validate(merged)
    except ValidationError as exc:
        missing = exc.errors()[0]["type"] == "missing"
        hint = "; write it in the domain or in `defaults:` (as params.yaml does)" if missing else ""
        raise BcoError(f"{path}: {first_problem(exc, _origin(data))}{hint}") from None


def load_study(path: Path | str) -> dict[str, Any]:
    """paper/params.yaml as a mapping with an 'adversarial' mapping of 'domains'."""
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: study params file not found")
    data = _read_yaml(path)
    node = data.get("adversarial") if isinstance(data, dict) else None
    if not isinstance(node, dict) or not isinstance(node.get("domains"), dict):
        raise BcoError(f"{path}: expected an 'adversarial' mapping with a 'domains' mapping")
    _mappings(path, node, "adversarial.")
    return data


def check_study(path: Path | str, params: Params) -> StudyParams:
    """paper/params.yaml checked against its schema and against the tool's params: every study
    domain is one of params.yaml's domains."""
    data = load_study(path)
    node = data["adversarial"]
    merged = {**data, "adversarial": {**node, "domains": merged_domains(data, "adversarial")}}
    try:
        study = StudyParams.model_validate(merged)
    except ValidationError as exc:
        raise BcoError(f"{path}: {first_problem(exc, _origin(node, ('adversarial',)))}") from None
    unknown = sorted(set(study.adversarial.domains) - set(params.domains))
    if unknown:
        raise BcoError(f"{path}: adversarial.domains {unknown} are not domains of params.yaml")
    without = sorted(d for d in study.adversarial.domains if params.domains[d].expert is None)
    if without:
        raise BcoError(
            f"{path}: adversarial.domains {without} have no expert in params.yaml; GAIL, GAIfO "
            "and FEM train their generator with the expert's settings"
        )
    if study.sweep is not None:
        _check_sweep(path, study.sweep, params, set(study.adversarial.domains))
    return study


def _check_sweep(
    path: Path | str, sweep: SweepParams, params: Params, adversarial: set[str]
) -> None:
    """Every swept domain is a domain of params.yaml, with the demos its counts ask for."""
    for key, names in (
        ("domain_seeds", sweep.domain_seeds),
        ("domain_alphas", sweep.domain_alphas),
    ):
        for name in names:
            if name not in sweep.domains:
                raise BcoError(f"{path}: sweep.{key}.{name}: not a domain of sweep.domains")
    for name, grid in sweep.domains.items():
        where = f"{path}: sweep.domains.{name}"
        if name not in params.domains:
            raise BcoError(f"{where}: not a domain of params.yaml")
        if params.domains[name].demos.source is not None:
            raise BcoError(
                f"{where}: its demos are imported (demos.source), and `bco sweep` runs only "
                "domains whose demos an expert records; run its seeds with `dvc exp run`"
            )
        recorded = params.domains[name].demos.episodes
        for method, counts in grid.items():
            too_many = [n for n in counts if n > recorded]
            if too_many:
                raise BcoError(
                    f"{where}.{method}: demo counts {too_many} exceed the {recorded} recorded "
                    f"(demos.episodes)"
                )
            if method in methods.ADVERSARIAL and name not in adversarial:
                raise BcoError(f"{where}.{method}: no adversarial settings for {name}")


def _origin(
    node: dict[str, Any], prefix: tuple[str, ...] = ()
) -> Callable[[tuple[Any, ...]], tuple[Any, ...]]:
    """Maps a merged domain's error location to where the value was written: the domain's own
    block, or `defaults` when the domain inherited it."""

    def where(loc: tuple[Any, ...]) -> tuple[Any, ...]:
        if len(loc) < len(prefix) + 3 or loc[len(prefix)] != "domains":
            return loc
        name, rest = loc[len(prefix) + 1], loc[len(prefix) + 2 :]
        if not has_key(node["domains"].get(name), rest) and has_key(node.get("defaults"), rest):
            return (*prefix, "defaults", *rest)
        return loc

    return where


def read_template() -> dict[str, Any]:
    """The stages of the generated pipelines (bco/pipelines.yaml, shipped with the package)."""
    return yaml.safe_load(TEMPLATE.read_text())


def check_written_keys(path: Path | str) -> dict[str, Any]:
    """The params file, every key it writes checked against the schema (unknown keys, types,
    ranges) without requiring the keys it leaves out: for the commands that read a few values
    of it (`report`, `compare`)."""
    data = load_params(path)
    blocks = {"defaults": data.get("defaults") or {}}
    blocks.update({f"domains.{n}": b or {} for n, b in data["domains"].items()})
    for where, block in blocks.items():  # as written: a problem is named where it is
        for section, values in block.items():
            field = DomainSettings.model_fields.get(section)
            if field is None:
                raise BcoError(f"{path}: {where}.{section}: unknown key (misspelled?)")
            model = field.annotation
            if section == "expert" or not isinstance(values, dict) or not isinstance(model, type):
                continue
            try:
                model.model_validate(values)
            except ValidationError as exc:
                raise BcoError(f"{path}: {where}.{section}.{first_problem(exc)}") from None
    return data
