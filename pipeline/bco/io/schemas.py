"""Declared schemas of the metadata bco files carry (parquet tables, model headers), checked on
every read with pydantic: a file that does not match is refused with one line naming the key."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Literal, get_type_hints

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)

from bco.errors import BcoError, first_problem
from bco.settings import (
    ENSEMBLE_MAX,
    HIDDEN_MAX,
    ActionPrior,
    Activation,
    InverseForm,
    StdHead,
)
from bco.types import Evaluation


class _Schema(BaseModel):
    model_config = ConfigDict(extra="allow", strict=False)


class ActionSpaceMeta(_Schema):
    kind: Literal["discrete", "continuous"]
    n: int = Field(ge=0)
    low: list[float]
    high: list[float]

    @model_validator(mode="after")
    def _consistent(self) -> ActionSpaceMeta:
        if self.kind == "discrete" and (self.n < 1 or self.low or self.high):
            raise ValueError("a discrete space has n >= 1 and no bounds")
        if self.kind == "continuous":
            if not self.low or len(self.low) != len(self.high):
                raise ValueError("a continuous space has as many low as high bounds (>= 1)")
            if any(lo > hi for lo, hi in zip(self.low, self.high, strict=True)):
                raise ValueError("a low bound is above its high bound")
        return self


class EnvMeta(_Schema):
    env_id: str = Field(min_length=1)
    env_kwargs: dict[str, Any] = Field(default_factory=dict)
    obs_dim: int = Field(ge=1)
    action_space: ActionSpaceMeta
    max_episode_steps: int | None = Field(default=None, ge=1)
    dt: float = Field(default=1.0, gt=0)

    @field_validator("dt")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError("must be finite")
        return value


class TableMeta(_Schema):
    """The 'bco' key of a parquet file's metadata."""

    schema_name: str = Field(alias="schema")
    schema_version: int = Field(ge=0)
    env: EnvMeta


class ArchitectureMeta(_Schema):
    hidden: list[int]
    activation: Activation
    std_head: StdHead = "fixed"
    ensemble: int = Field(1, ge=1, le=ENSEMBLE_MAX)
    form: InverseForm = "direct"
    prior: ActionPrior = "uniform"

    @field_validator("hidden")
    @classmethod
    def _positive(cls, value: list[int]) -> list[int]:
        if any(not 0 < h <= HIDDEN_MAX for h in value):
            raise ValueError(f"hidden layer sizes must be 1..{HIDDEN_MAX}")
        return value


class ModelHeader(_Schema):
    """The 'bco' entry of a model file's safetensors header."""

    format: Literal["bco.model"]
    schema_version: int = Field(ge=0)
    role: Literal["inverse_model", "policy", "expert"]
    env: EnvMeta
    architecture: ArchitectureMeta
    input_kind: Literal["state", "transition"]
    input_indices: list[int]
    input_clip: float | None = Field(default=None, gt=0)
    n_layers: int = Field(ge=1)
    info: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _consistent(self) -> ModelHeader:
        if self.n_layers != len(self.architecture.hidden) + 1:
            raise ValueError("n_layers does not match the architecture's hidden layers")
        bad = [i for i in self.input_indices if not 0 <= i < self.env.obs_dim]
        if bad or not self.input_indices:
            raise ValueError(
                f"input indices {bad or '[]'} are not features of the "
                f"{self.env.obs_dim}-dim observation"
            )
        if len(set(self.input_indices)) != len(self.input_indices):
            raise ValueError("input indices repeat a feature")
        return self


class ExpertSummary(_Schema):
    """An expert's summary (expert.json): what normalises the scores."""

    expert_return: float
    random_return: float
    env_id: str | None = None

    @field_validator("expert_return", "random_return")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError("must be a finite number")
        return value

    @model_validator(mode="after")
    def _apart(self) -> ExpertSummary:
        if abs(self.expert_return - self.random_return) < 1e-9:
            raise ValueError("expert and random returns are equal: scores cannot be normalised")
        return self


class _FiniteSchema(_Schema):
    model_config = ConfigDict(extra="allow", strict=False, allow_inf_nan=False)


def _fields_of(cls: type) -> dict[str, Any]:
    """A dataclass's fields as pydantic field definitions: its types and defaults."""
    hints = get_type_hints(cls)
    return {
        f.name: (hints[f.name], ... if f.default is dataclasses.MISSING else f.default)
        for f in dataclasses.fields(cls)
    }


EvaluationMetrics = create_model(
    "EvaluationMetrics",
    __base__=_FiniteSchema,
    __doc__="An evaluation's metrics file (`bco evaluate --metrics-out`): the evaluation's "
    "fields and the sha256 of the policy it played.",
    **_fields_of(Evaluation),
    policy_sha256=(str, Field(pattern="^[0-9a-f]{64}$")),
)


def validated(schema: type[_Schema], data: Any, path: Path | str, what: str) -> Any:
    """`data` checked against `schema`; a mismatch is one line naming the first bad key."""
    if not isinstance(data, dict):
        raise BcoError(f"{path}: {what} must be a JSON object, found {type(data).__name__}")
    try:
        return schema.model_validate(data)
    except ValidationError as exc:
        raise BcoError(f"{path}: {what} {first_problem(exc)}") from None
