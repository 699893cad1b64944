"""The params files' schema: params.yaml (its domains' blocks, `defaults:` filled in) and
paper/params.yaml (the study's adversarial settings and sweep grid), made of bco.settings'
section models. An unknown or misspelled key, a wrong type or an out-of-range value is refused
naming its key path (`bco check-params`, the first stage of the pipeline), instead of being
silently ignored by `dvc repro`."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from bco.envs import EnvSpec
from bco.settings import (
    AdversarialSettings,
    Alpha,
    BcoAlphaSettings,
    Count,
    DemosSettings,
    EvaluateSettings,
    ExpertSettings,
    ExploreSettings,
    ImportDemosSettings,
    InverseModelSettings,
    PolicySettings,
    ReferenceSettings,
    Section,
    SweptMethod,
)


class DomainSettings(Section):
    """One environment's block of params.yaml, `defaults:` filled in."""

    env_id: str = Field(min_length=1)
    """Gymnasium environment id."""
    env_kwargs: dict[str, Any] = Field(default_factory=dict)
    """Extra gymnasium.make kwargs."""
    expert: ExpertSettings | None = None
    """The domain's TRPO expert (`bco expert train`); none where demos come from `source`."""
    demos: DemosSettings
    import_demos: ImportDemosSettings = ImportDemosSettings()
    reference: ReferenceSettings = ReferenceSettings()
    explore: ExploreSettings
    inverse_model: InverseModelSettings
    policy: PolicySettings
    evaluate: EvaluateSettings
    bco_alpha: BcoAlphaSettings

    @model_validator(mode="after")
    def _demo_counts_recorded(self) -> DomainSettings:
        if self.demos.source is None and self.expert is None:
            raise ValueError("expert: required where demos.source is not set")
        if self.demos.source is not None:
            return self  # the file's episodes are counted when it is imported
        if self.demos.used > self.demos.episodes:
            raise ValueError(f"demos.used ({self.demos.used}) is more than demos.episodes")
        too_many = [n for n in self.bco_alpha.demo_counts if n > self.demos.episodes]
        if too_many:
            raise ValueError(f"bco_alpha.demo_counts {too_many} exceed demos.episodes")
        return self

    def env_spec(self) -> EnvSpec:
        """How to build the domain's environment."""
        return EnvSpec(self.env_id, dict(self.env_kwargs))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class AlphaParams(_Strict):
    alphas: list[Alpha]  # Table 1's alphas (paper/dvc.yaml); empty: no Table 1 runs at all


class Params(_Strict):
    defaults: dict[str, Any] = Field(default_factory=dict)
    """What every domain inherits; a domain's own block overrides it key by key."""
    domains: dict[str, DomainSettings] = Field(min_length=1)
    bco_alpha: AlphaParams

    @field_validator("defaults")
    @classmethod
    def _known_sections(cls, value: dict[str, Any]) -> dict[str, Any]:
        unknown = sorted(set(value) - set(DomainSettings.model_fields))
        if unknown:
            raise ValueError(f"not sections of a domain: {unknown}")
        return value


class StudyDomains(_Strict):
    defaults: dict[str, Any] = Field(default_factory=dict)
    domains: dict[str, AdversarialSettings] = Field(default_factory=dict)
    """The domains GAIL, GAIfO and FEM run on (each needs its expert); may be empty."""


class SweepParams(_Strict):
    """`bco sweep`'s grid: per domain, each method's demo counts, every one run at seeds
    0..seeds-1 (bco_alpha at every alpha of params.yaml's bco_alpha.alphas)."""

    seeds: Count
    domains: dict[str, dict[SweptMethod, list[Count]]] = Field(min_length=1)
    domain_seeds: dict[str, Count] = Field(default_factory=dict)
    """Seed counts of domains that run fewer than `seeds` (where each cell takes minutes)."""
    domain_alphas: dict[str, list[Alpha]] = Field(default_factory=dict)
    """BCO(alpha)'s alphas on domains that run fewer than params.yaml's bco_alpha.alphas."""


class StudyParams(_Strict):
    """paper/params.yaml: the settings of the paper's study that the tool's pipeline lacks."""

    adversarial: StudyDomains
    sweep: SweepParams | None = None


def setting_default(path: str) -> Any:
    """The default of a domain's setting 'section.field' (None where there is none)."""
    section, _, name = path.partition(".")
    field = DomainSettings.model_fields.get(section)
    model = field.annotation if field is not None else None
    if section == "adversarial":
        model = AdversarialSettings
    if not isinstance(model, type) or name not in model.model_fields:
        return None
    return model.model_fields[name].get_default(call_default_factory=True)
