"""Stage `improve`: BCO(alpha), the post-demonstration improvement loop (Algorithm 1, line 4 on).

Starting from BCO(0)'s pre-demonstration data and inverse model, each iteration runs the current
policy for M = alpha * |I_pre| interactions, appends them to the inverse model's data, continues
training the inverse model on all of it, re-infers the demonstrator's actions, continues training
the policy on them and evaluates it. Iteration 0 is BCO(0) on the same demonstrations.

It is a composition of the single stages' core functions (inverse model, inference, cloning,
evaluation, rollouts); only the loop, its stopping rules and its bookkeeping live here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bco.artifacts import Demos, InferredActions, Transitions, model_sha256
from bco.clone import behavioral_clone
from bco.errors import BcoError
from bco.evaluate import evaluate
from bco.expert import ExpertReference
from bco.infer import CONFIDENCE_BAND, infer_demo_actions
from bco.inverse_model import fit_inverse_model
from bco.models import Architecture, Model, TrainConfig
from bco.rollout import ContinuingRollout

STOP_TARGET = "target score reached"
STOP_PATIENCE = "no improvement"
STOP_ITERATIONS = "iteration budget spent"
STOP_INTERACTIONS = "interaction budget spent"


@dataclass(frozen=True)
class ImproveSettings:
    """How long BCO(alpha) runs and how each iteration is judged."""

    alpha: float
    max_iterations: int = 50
    patience: int = 10  # iterations without a better score before stopping
    max_post_interactions: int | None = None
    target_score: float | None = None  # stop once the per-iteration score reaches this
    eval_episodes: int = 20  # per iteration, to judge improvement
    refit_max_epochs: int = 100  # each refit continues from the previous iteration's weights,
    refit_patience: int = 5  # so it needs far fewer epochs than training from scratch
    eval_seed: int = 2_000_000
    rollout_seed: int = 3_000_000
    seed: int = 0
    workers: int = 1

    def __post_init__(self) -> None:
        if not self.alpha > 0:
            raise BcoError(f"--alpha must be positive, got {self.alpha} (alpha 0 is BCO(0))")
        if self.max_iterations < 1 or self.patience < 1 or self.eval_episodes < 1:
            raise BcoError("max iterations, patience and evaluation episodes must be positive")

    def interactions_per_iteration(self, pre_demo: int) -> int:
        """M = alpha * |I_pre|, at least one interaction."""
        return max(1, round(self.alpha * pre_demo))


@dataclass
class ImproveResult:
    rows: list[dict[str, Any]]  # one per iteration, the columns of artifacts.ITERATION_COLUMNS
    inferred: list[InferredActions]  # the audit file of every iteration
    bco0_policy: Model  # iteration 0: BCO(0) on the same demos
    best_policy: Model
    final_policy: Model
    final_inverse_model: Model
    best_iteration: int
    stop_reason: str
    pre_demo_interactions: int
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def post_demo_interactions(self) -> int:
        return int(self.rows[-1]["post_demo_interactions"])

    @property
    def post_demo_interactions_to_best(self) -> int:
        return int(self.rows[self.best_iteration]["post_demo_interactions"])


def improve(
    exploration: Transitions,
    inverse_model: Model,
    demos: Demos,
    reference: ExpertReference,
    settings: ImproveSettings,
    policy_arch: Architecture,
    policy_config: TrainConfig,
    idm_config: TrainConfig,
    on_iteration: Callable[[dict[str, Any]], None] | None = None,
) -> ImproveResult:
    """Run BCO(alpha) until a stopping rule fires; keep the best policy by evaluation score.

    `policy_config` trains iteration 0's policy from scratch; refits (inverse model with
    `idm_config`'s learning rate and batch size, and the policy) stop by the settings' refit
    epochs and patience.
    """
    refit = {"max_epochs": settings.refit_max_epochs, "patience": settings.refit_patience}
    idm_refit = dataclasses.replace(idm_config, **refit)
    policy_refit = dataclasses.replace(policy_config, **refit)
    info = demos.env
    if exploration.env != info:
        raise BcoError(
            f"exploration data is for {exploration.env.env_id}, the demos for {info.env_id}"
        )
    pre_demo = len(exploration)
    m = settings.interactions_per_iteration(pre_demo)
    data = exploration
    idm = inverse_model
    policy: Model | None = None
    rows: list[dict[str, Any]] = []
    audits: list[InferredActions] = []
    best_score, best_iteration, best_policy = -np.inf, 0, None
    post, evaluation_steps, since_best = 0, 0, 0
    stop_reason = STOP_ITERATIONS
    # The agent's own interaction carries on across iterations (the environment is not reset
    # between them), so a small alpha still sees whole episodes over several iterations.
    agent = ContinuingRollout(info, seed=settings.rollout_seed)

    for iteration in range(settings.max_iterations + 1):
        idm_loss = float(idm.info.get("metrics", {}).get("val_loss", np.nan))
        if iteration > 0:
            assert policy is not None
            fresh = agent.run(policy, m, label=f"bco-iteration-{iteration}")
            post += len(fresh)
            data = data.extend(fresh)
            idm, idm_metrics = fit_inverse_model(
                data, idm.input_indices, idm.architecture, idm_refit, settings.seed + iteration,
                init=idm,
            )  # fmt: skip
            idm_loss = float(idm_metrics["val_loss"])
        inferred = infer_demo_actions(demos, idm, model_sha256(idm), iteration)
        changed = _changed_share(audits[-1], inferred) if audits else 0.0
        audits.append(inferred)
        policy, _ = behavioral_clone(
            info, inferred.obs, inferred.actions, policy_arch,
            policy_config if policy is None else policy_refit, settings.seed + iteration,
            init=policy,
        )  # fmt: skip
        returns, metrics = evaluate(
            policy, settings.eval_episodes, settings.eval_seed + 10_000 * iteration, reference,
            workers=settings.workers,
        )  # fmt: skip
        evaluation_steps += int(returns.lengths.sum())
        score = float(metrics["normalized_score"])
        row = {
            "iteration": iteration,
            "post_demo_interactions": post,
            "idm_samples": len(data),
            "mean_return": float(metrics["mean_return"]),
            "stderr_return": float(metrics["stderr_return"]),
            "normalized_score": score,
            "idm_val_loss": idm_loss,
            "changed_share": changed,
            "evaluation_interactions": evaluation_steps,
        }
        rows.append(row)
        if iteration == 0:
            bco0_policy = policy
        if on_iteration is not None:
            on_iteration(row)
        if score > best_score:
            best_score, best_iteration, best_policy, since_best = score, iteration, policy, 0
        else:
            since_best += 1
        if settings.target_score is not None and score >= settings.target_score:
            stop_reason = STOP_TARGET
            break
        if since_best >= settings.patience:
            stop_reason = STOP_PATIENCE
            break
        if settings.max_post_interactions is not None and post + m > settings.max_post_interactions:
            stop_reason = STOP_INTERACTIONS
            break

    assert policy is not None and best_policy is not None
    return ImproveResult(
        rows=rows,
        inferred=audits,
        bco0_policy=bco0_policy,
        best_policy=best_policy,
        final_policy=policy,
        final_inverse_model=idm,
        best_iteration=best_iteration,
        stop_reason=stop_reason,
        pre_demo_interactions=pre_demo,
        meta={"alpha": settings.alpha, "interactions_per_iteration": m},
    )


def _changed_share(before: InferredActions, after: InferredActions) -> float:
    """Share of demo transitions whose inferred action changed since the last iteration.

    Continuous actions count as changed when any dimension moved by more than the confidence
    band (5% of the action range), the same tolerance the audit file's confidence uses.
    """
    if after.env.action_space.is_discrete:
        return float(np.mean(before.actions != after.actions))
    space = after.env.action_space
    band = CONFIDENCE_BAND * (np.asarray(space.high) - np.asarray(space.low))
    moved = np.abs(np.asarray(after.actions) - np.asarray(before.actions)) > band
    return float(moved.any(axis=1).mean())
