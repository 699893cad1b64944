"""BCO(0) as one chain of steps, each taking its settings section and returning its result with
its metrics: explore and fit the inverse model (the pre-demonstration work), then infer the demo
actions and clone the policy. The stage commands run one step each and write its files; the
sweep cells and BCO(alpha)'s iteration 0 run the same steps in a row, so a sweep cell is the
pipeline's run by construction."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bco.envs import EnvInfo, EnvSpec
from bco.errors import BcoError
from bco.models import Architecture, Model, TrainConfig
from bco.settings import EvaluateSettings, ExploreSettings, InverseModelSettings, PolicySettings
from bco.stages.clone import behavioral_clone, sample_weights
from bco.stages.explore import explore
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.types import (
    Demos,
    EpochFn,
    Evaluation,
    ExpertReference,
    InferredActions,
    ProgressFn,
    Transitions,
)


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


def check_given_policy(policy: Model, settings: PolicySettings, env: EnvInfo) -> None:
    """Refuse a BCO(0) policy given to BCO(alpha) that its refits could not continue as the
    policy settings describe: another environment, or another architecture."""
    if policy.env != env:
        raise BcoError(f"the BCO(0) policy acts in {policy.env.env_id}, the demos in {env.env_id}")
    wanted = Architecture.of(settings)
    if policy.architecture != wanted:
        raise BcoError(
            f"the BCO(0) policy is a {_described(policy.architecture)} model, the policy "
            f"settings ask for {_described(wanted)}: clone it with the same settings"
        )


def check_given_evaluation(
    evaluation: Evaluation, env: EnvInfo, final: EvaluateSettings, reference: ExpertReference
) -> None:
    """Refuse a BCO(0) evaluation given to BCO(alpha) that is not its final evaluation's
    protocol: another environment, other episodes or start states, sampled actions, or other
    reference returns."""
    if evaluation.env_id != env.env_id:
        raise BcoError(f"the BCO(0) evaluation is of {evaluation.env_id}, not {env.env_id}")
    ran = (evaluation.episodes, evaluation.seed, evaluation.deterministic)
    if ran != (final.episodes, final.seed, True):
        raise BcoError(
            f"the BCO(0) evaluation ran {evaluation.episodes} "
            f"{'deterministic' if evaluation.deterministic else 'stochastic'} episodes from "
            f"seed {evaluation.seed}, the final evaluation runs {final.episodes} deterministic "
            f"ones from seed {final.seed}: evaluate BCO(0) by the same protocol"
        )
    score = reference.normalize(evaluation.mean_return)
    if (evaluation.random_return, evaluation.normalized_score) != (reference.random_return, score):
        raise BcoError(
            f"the BCO(0) evaluation is normalised by other returns (random "
            f"{evaluation.random_return}, score {evaluation.normalized_score}) than this run's "
            f"(random {reference.random_return}, score {score}): give both the same reference"
        )


def _described(arch: Architecture) -> str:
    members = f", {arch.ensemble} members" if arch.ensemble > 1 else ""
    return f"{arch.describe()} ({arch.activation}, std {arch.std_head}{members})"
