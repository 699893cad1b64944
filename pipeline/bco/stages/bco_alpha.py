"""Stage `bco-alpha`: BCO(alpha), the post-demonstration improvement loop (Algorithm 1, line 4 on).

Starting from BCO(0)'s pre-demonstration data and inverse model, each iteration runs the current
policy for M = alpha * |I_pre| interactions, appends them to the inverse model's data, continues
training the inverse model on all of it, re-infers the demonstrator's actions, continues training
the policy on them and evaluates it. Iteration 0 is BCO(0) on the same demonstrations: cloned
here, or BCO(0)'s policy as the pipeline's `behavioral-clone` wrote it (with its evaluation, the
final one's protocol), so that the pipeline trains and evaluates BCO(0) once.

It is a composition of the single stages' core functions (inverse model, inference, cloning,
evaluation, rollouts); only the loop, its stopping rules and its bookkeeping live here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bco import seeds
from bco.errors import BcoError
from bco.models import Model, TrainConfig, same_weights, transition_features
from bco.rollout import ContinuingRollout
from bco.settings import (
    BcoAlphaSettings,
    EvaluateSettings,
    InverseModelSettings,
    PolicySettings,
)
from bco.stages import bco0
from bco.stages.evaluate import evaluate
from bco.stages.infer import changed_share, infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.types import (
    Demos,
    Evaluation,
    ExpertReference,
    InferredActions,
    IterationRecord,
    Transitions,
)

STOP_TARGET = "target score reached"
STOP_PATIENCE = "no improvement"
STOP_ITERATIONS = "iteration budget spent"
STOP_INTERACTIONS = "interaction budget spent"

ModelHash = Callable[[Model], str]
"""The sha256 a model's file would have (bco.io.model_sha256): audit files name their model."""


@dataclass(frozen=True)
class BcoAlphaRun:
    """One BCO(alpha) run's sections: the loop's, the final evaluation's, the policy's cloning
    (iteration 0 trains it from scratch, as `behavioral-clone` does, so iteration 0 is the
    pipeline's BCO(0)) and the inverse model's refits (its learning rate and batch size).
    Every refit stops by the loop's refit epochs and patience."""

    loop: BcoAlphaSettings
    final: EvaluateSettings
    policy: PolicySettings
    inverse_model: InverseModelSettings

    def judging_seed(self, iteration: int) -> int:
        """First reset seed of the episodes judging `iteration`, in this run's seed's range."""
        shared = self.loop.judge == "shared"
        return seeds.bco_alpha_evaluation_seed(self.loop.seed, 0 if shared else iteration)

    def rollout_seed(self) -> int:
        """Reset seed of the first post-demonstration episode (and its action stream)."""
        return seeds.bco_alpha_rollout_seed(self.loop.seed)

    def interactions_per_iteration(self, pre_demo: int) -> int:
        """M = alpha * |I_pre|, at least one interaction."""
        return max(1, round(self.loop.alpha * pre_demo))

    def refits(self) -> tuple[TrainConfig, TrainConfig]:
        """The inverse model's and the policy's refit training."""
        loop = self.loop
        refit = {"max_epochs": loop.refit_max_epochs, "patience": loop.refit_patience}
        idm = TrainConfig.of(
            self.inverse_model,
            **refit,
            val_fraction=self.policy.val_fraction,
            epoch_samples=loop.refit_samples or None,
        )
        return idm, TrainConfig.of(self.policy, **refit)


@dataclass
class BcoAlphaResult:
    """Everything one BCO(alpha) run produced, iteration by iteration."""

    rows: list[IterationRecord]
    inferred: list[InferredActions]  # the audit file of every iteration
    bco0_policy: Model  # iteration 0: BCO(0) on the same demos
    best_policy: Model
    final_policy: Model
    final_inverse_model: Model
    best_iteration: int
    stop_reason: str
    pre_demo_interactions: int
    interactions_per_iteration: int

    @property
    def post_demo_interactions(self) -> int:
        return self.rows[-1].post_demo_interactions

    @property
    def post_demo_interactions_to_best(self) -> int:
        return self.rows[self.best_iteration].post_demo_interactions


@dataclass
class _Loop:
    """The loop's running state."""

    data: Transitions
    idm: Model
    policy: Model | None = None
    rows: list[IterationRecord] = field(default_factory=list)
    audits: list[InferredActions] = field(default_factory=list)
    post: int = 0
    evaluation_steps: int = 0
    best_score: float = -np.inf
    best_iteration: int = 0
    best_policy: Model | None = None
    since_best: int = 0
    judged: Model | None = None  # the policy the last judging episodes were played by
    # The inverse model's inputs of every transition in `data`, extended with it: a refit
    # needs them all, and building them again from every transition costs more than the refit.
    features: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.features = self._inputs(self.data)

    def extend(self, fresh: Transitions) -> None:
        self.data = self.data.extend(fresh)
        self.features = np.concatenate([self.features, self._inputs(fresh)])

    def _inputs(self, transitions: Transitions) -> np.ndarray:
        indices = list(self.idm.input_indices)
        return transition_features(transitions.obs, transitions.next_obs, indices)


def run_bco_alpha(
    exploration: Transitions,
    inverse_model: Model,
    demos: Demos,
    *,
    reference: ExpertReference,
    settings: BcoAlphaRun,
    model_hash: ModelHash,
    bco0_policy: Model | None = None,
    workers: int = 1,
    on_iteration: Callable[[IterationRecord], None] | None = None,
) -> BcoAlphaResult:
    """Run BCO(alpha) until a stopping rule fires; keep the best policy by evaluation score.

    `bco0_policy`: iteration 0's policy where BCO(0) has cloned it already (checked by
    `bco0.check_given_policy`); else iteration 0 clones it by the policy settings."""
    info = demos.env
    if exploration.env != info:
        raise BcoError(
            f"exploration data is for {exploration.env.env_id}, the demos for {info.env_id}"
        )
    if bco0_policy is not None:
        bco0.check_given_policy(bco0_policy, settings.policy, info)
    idm_refit, policy_refit = settings.refits()
    m = settings.interactions_per_iteration(len(exploration))
    loop = _Loop(data=exploration, idm=inverse_model, policy=bco0_policy)
    stop_reason = STOP_ITERATIONS
    # The agent's own interaction carries on across iterations (the environment is not reset
    # between them), so a small alpha still sees whole episodes over several iterations.
    agent = ContinuingRollout(info, seed=settings.rollout_seed())
    bco0_policy: Model | None = None
    for iteration in range(settings.loop.max_iterations + 1):
        idm_loss = float(loop.idm.info.get("metrics", {}).get("val_loss", np.nan))
        if iteration > 0:
            assert loop.policy is not None
            fresh = agent.run(loop.policy, m, label=f"bco-iteration-{iteration}")
            loop.post += len(fresh)
            loop.extend(fresh)
            loop.idm, idm_metrics = fit_inverse_model(
                loop.data,
                loop.idm.input_indices,
                arch=loop.idm.architecture,
                config=idm_refit,
                seed=seeds.refit_seed(settings.loop.seed, iteration),
                init=loop.idm,
                features=loop.features,
            )
            idm_loss = float(idm_metrics["val_loss"])
        record = _iterate(
            loop,
            demos,
            iteration=iteration,
            idm_loss=idm_loss,
            reference=reference,
            settings=settings,
            policy_refit=policy_refit,
            model_hash=model_hash,
            workers=workers,
        )
        if iteration == 0:
            bco0_policy = loop.policy
        if on_iteration is not None:
            on_iteration(record)
        stop = _stop_reason(loop, record, settings, m)
        if stop is not None:
            stop_reason = stop
            break
    assert loop.policy is not None and loop.best_policy is not None and bco0_policy is not None
    return BcoAlphaResult(
        rows=loop.rows,
        inferred=loop.audits,
        bco0_policy=bco0_policy,
        best_policy=loop.best_policy,
        final_policy=loop.policy,
        final_inverse_model=loop.idm,
        best_iteration=loop.best_iteration,
        stop_reason=stop_reason,
        pre_demo_interactions=len(exploration),
        interactions_per_iteration=m,
    )


def _iterate(
    loop: _Loop,
    demos: Demos,
    *,
    iteration: int,
    idm_loss: float,
    reference: ExpertReference,
    settings: BcoAlphaRun,
    policy_refit: TrainConfig,
    model_hash: ModelHash,
    workers: int,
) -> IterationRecord:
    """Re-infer the demo actions, re-clone the policy, judge it; record the iteration."""
    inferred = infer_demo_actions(
        demos, loop.idm, model_sha256=model_hash(loop.idm), iteration=iteration
    )
    changed = changed_share(loop.audits[-1], inferred) if loop.audits else 0.0
    loop.audits.append(inferred)
    # Iteration 0 clones from scratch with the policy section's training (BCO(0)'s step),
    # unless BCO(0)'s policy was given.
    if iteration > 0 or loop.policy is None:
        loop.policy, _ = bco0.clone(
            inferred,
            settings.policy,
            seed=seeds.refit_seed(settings.loop.seed, iteration),
            config=None if iteration == 0 else policy_refit,
            init=None if iteration == 0 else loop.policy,
        )
    mean_return, stderr_return, score = _judge(loop, settings, iteration, reference, workers)
    record = IterationRecord(
        iteration=iteration,
        post_demo_interactions=loop.post,
        idm_samples=len(loop.data),
        mean_return=mean_return,
        stderr_return=stderr_return,
        normalized_score=score,
        idm_val_loss=idm_loss,
        changed_share=changed,
        evaluation_interactions=loop.evaluation_steps,
    )
    loop.rows.append(record)
    return record


def _judge(
    loop: _Loop, settings: BcoAlphaRun, iteration: int, reference: ExpertReference, workers: int
) -> tuple[float, float, float]:
    """The policy's judged mean return, its standard error and normalized score.

    A shared judge plays the same start states every iteration, and the policies act
    deterministically, so a policy whose weights equal the last judged one's would replay the
    same episodes: its last score is reused and no interaction is spent on it."""
    assert loop.policy is not None
    if settings.loop.judge == "shared" and same_weights(loop.judged, loop.policy):
        last = loop.rows[-1]
        return last.mean_return, last.stderr_return, last.normalized_score
    # Not validated: a run's judging seeds lie beyond the user's seed range by design
    # (seeds.RUN_SEED_STRIDE), so two runs' seeds never share an episode.
    judging = EvaluateSettings.model_construct(
        episodes=settings.loop.eval_episodes, seed=settings.judging_seed(iteration)
    )
    returns, judged = evaluate(loop.policy, judging, reference, workers=workers)
    loop.evaluation_steps += int(returns.lengths.sum())
    loop.judged = loop.policy
    assert judged.normalized_score is not None
    return judged.mean_return, judged.stderr_return, float(judged.normalized_score)


def _stop_reason(loop: _Loop, record: IterationRecord, settings: BcoAlphaRun, m: int) -> str | None:
    """Track the best policy; the rule that ends the loop after this iteration, if any."""
    score = record.normalized_score
    if score > loop.best_score:
        loop.best_score, loop.best_iteration, loop.best_policy = (
            score,
            record.iteration,
            loop.policy,
        )
        loop.since_best = 0
    else:
        loop.since_best += 1
    target, budget = settings.loop.target_score, settings.loop.max_post_interactions
    if target and score >= target:
        return STOP_TARGET
    if loop.since_best >= settings.loop.patience:
        return STOP_PATIENCE
    if budget and loop.post + m > budget:
        return STOP_INTERACTIONS
    return None


@dataclass(frozen=True)
class BcoAlphaSummary:
    """The metrics file of a BCO(alpha) run: interactions, stopping, and the final scores."""

    env_id: str
    alpha: float
    demo_episodes: int
    pre_demo_interactions: int
    interactions_per_iteration: int
    post_demo_interactions: int
    post_demo_interactions_to_best: int
    evaluation_interactions: int
    total_interactions: int
    """Every interaction that chose the returned policy: pre-demo + post-demo + judging
    (the final evaluation only reports on it). The paper counts post-demo ones alone."""
    judge: str
    iterations: int
    best_iteration: int
    stop_reason: str
    bco0_normalized_score: float | None
    bco0_mean_return: float
    bco0_stderr_return: float
    best_iteration_score: float
    final_policy_iteration_score: float
    episodes: int
    mean_return: float
    stderr_return: float
    expert_return: float | None
    random_return: float | None
    normalized_score: float | None
    cloning: dict[str, Any]
    """How the inferred labels counted in every iteration's cloning (as policy.json says)."""

    def to_dict(self) -> dict[str, Any]:
        return {**{k: v for k, v in self.__dict__.items() if k != "cloning"}, **self.cloning}


def summarize(
    result: BcoAlphaResult,
    demos: Demos,
    *,
    settings: BcoAlphaRun,
    reference: ExpertReference,
    bco0_evaluation: Evaluation | None = None,
    workers: int = 1,
) -> BcoAlphaSummary:
    """The run's metrics: its iterations, and the final evaluation of its best policy and of
    BCO(0) on the same demos under the same protocol (what BCO(alpha) has to improve on).
    `bco0_evaluation`: that evaluation of `result.bco0_policy` where it ran already (checked by
    `bco0.check_given_evaluation`)."""
    final = settings.final
    if bco0_evaluation is not None:
        bco0.check_given_evaluation(bco0_evaluation, result.bco0_policy.env, final, reference)
    # Same policy, same episodes, same evaluation: each policy is evaluated at most once, and
    # not at all where its evaluation is given (BCO(0) that stayed the best included).
    known = {} if bco0_evaluation is None else {id(result.bco0_policy): bco0_evaluation}

    def evaluated(policy: Model) -> Evaluation:
        if id(policy) not in known:
            known[id(policy)] = evaluate(policy, final, reference, workers=workers)[1]
        return known[id(policy)]

    best, first = evaluated(result.best_policy), evaluated(result.bco0_policy)
    return BcoAlphaSummary(
        env_id=demos.env.env_id,
        alpha=settings.loop.alpha,
        demo_episodes=demos.n_episodes,
        pre_demo_interactions=result.pre_demo_interactions,
        interactions_per_iteration=result.interactions_per_iteration,
        post_demo_interactions=result.post_demo_interactions,
        post_demo_interactions_to_best=result.post_demo_interactions_to_best,
        evaluation_interactions=result.rows[-1].evaluation_interactions,
        total_interactions=result.pre_demo_interactions
        + result.post_demo_interactions
        + result.rows[-1].evaluation_interactions,
        judge=settings.loop.judge,
        iterations=len(result.rows) - 1,
        best_iteration=result.best_iteration,
        stop_reason=result.stop_reason,
        bco0_normalized_score=first.normalized_score,
        bco0_mean_return=first.mean_return,
        bco0_stderr_return=first.stderr_return,
        best_iteration_score=result.rows[result.best_iteration].normalized_score,
        final_policy_iteration_score=result.rows[-1].normalized_score,
        episodes=best.episodes,
        mean_return=best.mean_return,
        stderr_return=best.stderr_return,
        expert_return=best.expert_return,
        random_return=best.random_return,
        normalized_score=best.normalized_score,
        cloning=_cloning(settings.policy),
    )


def _cloning(policy: PolicySettings) -> dict[str, Any]:
    labels: dict[str, Any] = {"weighting": policy.weighting}
    if policy.weighting == "drop":
        labels["drop_fraction"] = policy.drop_fraction
    return labels
