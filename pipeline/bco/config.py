"""params.yaml: loading and its declared schema (`bco check-params`), and access for the commands
that read it directly: `expert train` (a domain's expert block), `imitate --generator` (a
FILE:KEY block of TRPO settings) and `report` (demo counts).
Pipeline stages otherwise get their values as command-line flags from dvc.yaml, so DVC sees
every value in the command."""

from __future__ import annotations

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
    node: object = load_params(Path(path), hint=f"{option} FILE:KEY")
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
    demo_counts: list[Count]  # empty: no BCO(alpha) run for this domain
    max_iterations: Count
    patience: Count
    eval_episodes: Count
    refit_max_epochs: Count
    refit_patience: Count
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
    policy: TrainParams
    evaluate: EvaluateParams
    adversarial: AdversarialParams
    bco_alpha: BcoAlphaParams

    @model_validator(mode="after")
    def _demo_counts_recorded(self) -> DomainParams:
        too_many = [n for n in self.bco_alpha.demo_counts if n > self.demos.episodes]
        if too_many:
            raise ValueError(f"bco_alpha.demo_counts {too_many} exceed demos.episodes")
        return self


class AlphaParams(_Strict):
    alphas: list[Alpha]  # empty: no BCO(alpha) runs at all


class Params(_Strict):
    domains: dict[str, DomainParams] = Field(min_length=1)
    bco_alpha: AlphaParams


def _trpo_keys() -> set[str]:
    """rl-zoo3's own keys and TRPO's constructor arguments (sb3-contrib, imported lazily)."""
    import inspect

    from sb3_contrib import TRPO

    return set(inspect.signature(TRPO.__init__).parameters) - {"self", "env"} | ZOO_KEYS


def check_params(path: Path | str) -> Params:
    """The params file checked against the schema; the first problem names its key path."""
    data = load_params(path)
    try:
        return Params.model_validate(data)
    except ValidationError as exc:
        raise BcoError(f"{path}: {first_problem(exc)}") from None
