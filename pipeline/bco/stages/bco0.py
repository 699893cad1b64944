"""BCO(0) as one chain of steps, each taking its settings section and returning its result with
its metrics: explore and fit the inverse model (the pre-demonstration work), then infer the demo
actions and clone the policy. The stage commands run one step each and write its files; the
sweep cells and BCO(alpha)'s iteration 0 run the same steps in a row, so a sweep cell is the
pipeline's run by construction."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bco.envs import EnvSpec
from bco.models import Architecture, Model, TrainConfig
from bco.settings import ExploreSettings, InverseModelSettings, PolicySettings
from bco.stages.clone import behavioral_clone, sample_weights
from bco.stages.explore import explore
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.types import Demos, EpochFn, InferredActions, ProgressFn, Transitions


@dataclass(frozen=True)
class PreDemo:
    """BCO's pre-demonstration work for one domain and seed: I_pre and the inverse model."""

    transitions: Transitions
    inverse_model: Model
    metrics: dict[str, Any]


@dataclass(frozen=True)
class Bco0:
    """BCO(0)'s post-demonstration work: the inferred demo actions and the cloned policy."""

    inferred: InferredActions
    policy: Model
    policy_metrics: dict[str, Any]


def fit(
    transitions: Transitions,
    settings: InverseModelSettings,
    *,
    data_sha256: str = "",
    progress: EpochFn | None = None,
) -> tuple[Model, dict[str, Any]]:
    """`fit-inverse-model`: the inverse model an `inverse_model` section asks for."""
    return fit_inverse_model(
        transitions,
        transitions.env.feature_indices(settings.agent_features),
        arch=Architecture.of(settings),
        config=TrainConfig.of(settings),
        seed=settings.seed,
        data_sha256=data_sha256,
        progress=progress,
    )


def clone(
    inferred: InferredActions,
    settings: PolicySettings,
    *,
    seed: int | None = None,
    config: TrainConfig | None = None,
    init: Model | None = None,
    data_sha256: str = "",
    progress: EpochFn | None = None,
) -> tuple[Model, dict[str, Any]]:
    """`behavioral-clone`: the policy a `policy` section asks for, on the inferred actions
    weighted as it says; `seed`, `config` and `init` replace the section's for BCO(alpha)'s
    iterations. The metrics say how the labels counted (with `drop`, how many were left out)."""
    weights = sample_weights(inferred, settings.weighting, settings.drop_fraction)
    model, metrics = behavioral_clone(
        inferred.env,
        inferred.obs,
        inferred.actions,
        arch=Architecture.of(settings),
        config=config or TrainConfig.of(settings),
        seed=settings.seed if seed is None else seed,
        data_sha256=data_sha256,
        progress=progress,
        init=init,
        weights=weights,
    )
    metrics = {**metrics, "weighting": settings.weighting}
    if weights is not None and settings.weighting == "drop":
        metrics["dropped_transitions"] = int((weights == 0).sum())
    return model, metrics


def pre_demonstration(
    spec: EnvSpec,
    exploration: ExploreSettings,
    inverse_model: InverseModelSettings,
    *,
    demos: Demos | None = None,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> PreDemo:
    """`explore` (an auto exploration chooses itself by the `demos`' states) then
    `fit-inverse-model`."""
    transitions = explore(
        spec,
        exploration,
        demos=demos,
        agent_features=inverse_model.agent_features,
        workers=workers,
        progress=progress,
    )
    model, metrics = fit(transitions, inverse_model)
    return PreDemo(transitions, model, metrics)


def post_demonstration(
    pre: PreDemo, demos: Demos, policy: PolicySettings, *, model_sha256: str = ""
) -> Bco0:
    """`infer-demo-actions` then `behavioral-clone`, on the pre-demonstration work."""
    inferred = infer_demo_actions(demos, pre.inverse_model, model_sha256=model_sha256, iteration=0)
    model, metrics = clone(inferred, policy)
    return Bco0(inferred, model, metrics)
