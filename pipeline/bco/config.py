"""params.yaml and paper/params.yaml: loading, the `defaults:` block every domain inherits, the
declared schemas (`bco check-params`), and access for the commands that read params directly:
`expert train` (a domain's expert block), `imitate --generator` (a FILE:KEY block of TRPO
settings) and `report` (demo counts).
Pipeline stages otherwise get their values as command-line flags from the generated dvc.yaml
files (bco.pipelines), so DVC sees every value in the command."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from bco import limits
from bco.envs import EnvSpec, parse_indices
from bco.errors import BcoError, first_problem

# Keys of an rl-zoo3 block that are not constructor arguments of the algorithm.
ZOO_KEYS = {"n_timesteps", "n_envs", "normalize", "policy", "policy_kwargs"}


def load_params(path: Path | str, hint: str = "--params") -> dict[str, Any]:
    """The params file as a mapping with a 'domains' mapping; `hint` names the option that
    chooses another file."""
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: params file not found (run from the repository root, or {hint})")
    try:
        data = yaml.safe_load(path.read_text())
    except UnicodeDecodeError:
        raise BcoError(f"{path}: not a text file; expected a YAML params file") from None
    except yaml.YAMLError as exc:
        raise BcoError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None
    if not isinstance(data, dict) or not isinstance(data.get("domains"), dict):
        raise BcoError(f"{path}: expected a 'domains' mapping")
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
    return {name: with_defaults(defaults, block) for name, block in node["domains"].items()}


def domain(params: dict[str, Any], name: str) -> dict[str, Any]:
    """One domain's block of the params, defaults filled in."""
    domains = merged_domains(params)
    if name not in domains:
        raise BcoError(f"unknown domain {name!r}; params.yaml defines {sorted(domains)}")
    return domains[name]


def env_spec(domain_params: dict[str, Any]) -> EnvSpec:
    """How to build a domain's environment."""
    return EnvSpec(domain_params["env_id"], dict(domain_params.get("env_kwargs") or {}))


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


# --------------------------------------------------------------------------- the params schema
# Every key params.yaml may hold, with its type and range: an unknown or misspelled key, a wrong
# type or an out-of-range value is refused naming its key path (`bco check-params`, the first
# stage of the pipeline), instead of being silently ignored by `dvc repro`.


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


Seed = Annotated[int, Field(ge=0, le=limits.SEED_MAX)]
Count = Annotated[int, Field(ge=1, le=limits.MANY)]
Steps = Annotated[int, Field(ge=1, le=limits.STEPS_MAX)]
Budget = Annotated[int, Field(ge=1, le=limits.BIG)]
Batch = Annotated[int, Field(ge=1, le=limits.BATCH_MAX)]
LearningRate = Annotated[float, Field(gt=0, le=limits.LR_MAX, allow_inf_nan=False)]
Fraction = Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)]
Alpha = Annotated[float, Field(gt=0, le=limits.ALPHA_MAX, allow_inf_nan=False)]
Activation = Literal["leaky_relu", "relu", "tanh"]


def _hidden_sizes(value: str) -> str:
    text = str(value).strip().lower()
    if text not in ("linear", "none", "") and not all(
        part.strip().isdigit() and 0 < int(part) <= limits.HIDDEN_MAX for part in text.split(",")
    ):
        raise ValueError(
            f"must be 'linear' or layer sizes of 1..{limits.HIDDEN_MAX} such as 100,100"
        )
    return text


def _feature_list(value: str) -> str:
    text = str(value).strip().lower()
    if text != "all":
        try:
            parse_indices(text, obs_dim=10**6)  # the syntax; the environment checks the range
        except BcoError as exc:
            raise ValueError(str(exc)) from None
    return text


Hidden = Annotated[str, BeforeValidator(lambda v: _hidden_sizes(str(v)))]
Features = Annotated[str, BeforeValidator(lambda v: _feature_list(str(v)))]


class DemosParams(_Strict):
    episodes: Count
    used: Count
    max_transitions: Steps | None = None
    seed: Seed

    @model_validator(mode="after")
    def _used_recorded(self) -> DemosParams:
        if self.used > self.episodes:
            raise ValueError(f"used ({self.used}) is more than the recorded episodes")
        return self


class ExploreParams(_Strict):
    steps: Steps
    seed: Seed


class TrainParams(_Strict):
    hidden: Hidden
    activation: Activation
    lr: LearningRate
    batch_size: Batch
    max_epochs: Count
    patience: Count
    val_fraction: Fraction
    seed: Seed


class InverseModelParams(TrainParams):
    agent_features: Features
    std_head: Literal["fixed", "input"]


class PolicyParams(TrainParams):
    weighting: Literal["none", "confidence", "drop"]
    drop_fraction: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]


class EvaluateParams(_Strict):
    episodes: Count
    seed: Seed


class AdversarialParams(_Strict):
    timesteps: Budget
    eval_every: Budget
    eval_episodes: Count
    disc_hidden: Hidden
    disc_lr: LearningRate
    disc_epochs: Count
    fem_decay: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]
    reward_sign: Literal["positive", "negative"]
    reward_features: Features
    seed: Seed


class BcoAlphaParams(_Strict):
    alpha: Alpha  # the tool's run (dvc.yaml), with demos.used demos
    demo_counts: list[Count]  # Table 1 (paper/dvc.yaml); empty: no Table 1 runs for the domain
    max_iterations: Count
    patience: Count
    eval_episodes: Count
    judge: Literal["shared", "fresh"]
    refit_max_epochs: Count
    refit_patience: Count
    refit_samples: Annotated[int, Field(ge=0, le=limits.BIG)]  # 0: every sample
    seed: Seed


class ExpertParams(_Strict):
    seed: Seed = 0
    hyperparams: dict[str, Any]
    stop_at_return: Annotated[float, Field(allow_inf_nan=False)] | None = None
    checkpoint_every: Annotated[int, Field(ge=0, le=limits.BIG)] = 0

    @field_validator("hyperparams")
    @classmethod
    def _trpo_settings(cls, value: dict[str, Any]) -> dict[str, Any]:
        if "n_timesteps" not in value:
            raise ValueError("an rl-zoo3 block needs n_timesteps")
        unknown = sorted(set(value) - _trpo_keys())
        if unknown:
            raise ValueError(f"not TRPO settings: {unknown}")
        return value


class DomainParams(_Strict):
    env_id: str = Field(min_length=1)
    env_kwargs: dict[str, Any] = Field(default_factory=dict)
    expert: ExpertParams
    demos: DemosParams
    explore: ExploreParams
    inverse_model: InverseModelParams
    policy: PolicyParams
    evaluate: EvaluateParams
    bco_alpha: BcoAlphaParams

    @model_validator(mode="after")
    def _demo_counts_recorded(self) -> DomainParams:
        too_many = [n for n in self.bco_alpha.demo_counts if n > self.demos.episodes]
        if too_many:
            raise ValueError(f"bco_alpha.demo_counts {too_many} exceed demos.episodes")
        return self


class AlphaParams(_Strict):
    alphas: list[Alpha]  # Table 1's alphas (paper/dvc.yaml); empty: no Table 1 runs at all


class Params(_Strict):
    defaults: dict[str, Any] = Field(default_factory=dict)
    """What every domain inherits; a domain's own block overrides it key by key."""
    domains: dict[str, DomainParams] = Field(min_length=1)
    bco_alpha: AlphaParams

    @field_validator("defaults")
    @classmethod
    def _known_sections(cls, value: dict[str, Any]) -> dict[str, Any]:
        unknown = sorted(set(value) - set(DomainParams.model_fields))
        if unknown:
            raise ValueError(f"not sections of a domain: {unknown}")
        return value


class StudyDomains(_Strict):
    defaults: dict[str, Any] = Field(default_factory=dict)
    domains: dict[str, AdversarialParams] = Field(min_length=1)


SWEPT_METHODS = ("bco0", "bc", "bco_alpha", "gail", "gaifo", "fem")
SweptMethod = Literal["bco0", "bc", "bco_alpha", "gail", "gaifo", "fem"]


class SweepParams(_Strict):
    """`bco sweep`'s grid: per domain, each method's demo counts, every one run at seeds
    0..seeds-1 (bco_alpha at every alpha of params.yaml's bco_alpha.alphas)."""

    seeds: Annotated[int, Field(ge=1, le=limits.MANY)]
    domains: dict[str, dict[SweptMethod, list[Count]]] = Field(min_length=1)
    domain_seeds: dict[str, Annotated[int, Field(ge=1, le=limits.MANY)]] = Field(
        default_factory=dict
    )
    """Seed counts of domains that run fewer than `seeds` (where each cell takes minutes)."""
    domain_alphas: dict[str, list[Annotated[float, Field(gt=0, le=limits.ALPHA_MAX)]]] = Field(
        default_factory=dict
    )
    """BCO(alpha)'s alphas on domains that run fewer than params.yaml's bco_alpha.alphas."""


class StudyParams(_Strict):
    """paper/params.yaml: the settings of the paper's study that the tool's pipeline lacks."""

    adversarial: StudyDomains
    sweep: SweepParams | None = None


def _trpo_keys() -> set[str]:
    """rl-zoo3's own keys and TRPO's constructor arguments (sb3-contrib, imported lazily)."""
    import inspect

    from sb3_contrib import TRPO

    return set(inspect.signature(TRPO.__init__).parameters) - {"self", "env"} | ZOO_KEYS


def check_params(path: Path | str) -> Params:
    """The params file checked against the schema, each domain with its defaults filled in;
    the first problem names its key path (under `defaults` where the value came from there)."""
    data = load_params(path)
    merged = {**data, "domains": merged_domains(data)}
    try:
        return Params.model_validate(merged)
    except ValidationError as exc:
        raise BcoError(f"{path}: {first_problem(exc, _origin(data))}") from None


def load_study(path: Path | str) -> dict[str, Any]:
    """paper/params.yaml as a mapping with an 'adversarial' mapping of 'domains'."""
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: study params file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except (UnicodeDecodeError, yaml.YAMLError):
        raise BcoError(f"{path}: not a valid YAML params file") from None
    node = data.get("adversarial") if isinstance(data, dict) else None
    if not isinstance(node, dict) or not isinstance(node.get("domains"), dict):
        raise BcoError(f"{path}: expected an 'adversarial' mapping with a 'domains' mapping")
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
        recorded = params.domains[name].demos.episodes
        for method, counts in grid.items():
            too_many = [n for n in counts if n > recorded]
            if too_many:
                raise BcoError(
                    f"{where}.{method}: demo counts {too_many} exceed the {recorded} recorded "
                    f"(demos.episodes)"
                )
            if method in ("gail", "gaifo", "fem") and name not in adversarial:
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
        if not _has(node["domains"].get(name), rest) and _has(node.get("defaults"), rest):
            return (*prefix, "defaults", *rest)
        return loc

    return where


def _has(block: Any, path: tuple[Any, ...]) -> bool:
    for part in path:
        if not isinstance(block, dict) or part not in block:
            return False
        block = block[part]
    return True
