"""Running one sweep cell from the stage cores, as the pipeline's stages run it: the same
settings give the same numbers as `dvc repro` (seed 0 is the pipeline's own run). Pure: inputs
in, one result row out; no files, no Ray."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

from bco.analysis.audit import score_inferred_actions
from bco.analysis.coverage import exploration_coverage
from bco.envs import EnvSpec
from bco.models import Architecture, Model, TrainConfig
from bco.settings import (
    EXPLORE_FIXED,
    AdversarialSettings,
    BcoAlphaSettings,
    EvaluateSettings,
    ExploreSettings,
    InverseModelSettings,
    PolicySettings,
)
from bco.stages import bco0
from bco.stages.bco0 import PreDemo
from bco.stages.evaluate import evaluate
from bco.sweeps.grid import ADVERSARIAL, BC, BCO0, BCO_ALPHA, CellPlan
from bco.types import DemoActions, Demos, ExpertReference

ModelHash = Any  # Callable[[Model], str]: bco.io.model_sha256, passed in by the driver
INFERENCE_KEYS = (
    "accuracy",
    "mae",
    "uncertainty_error_spearman",
    "least_certain_error",
    "rest_error",
    "least_certain_wrong_share",
)
"""The inference audit's figures a BCO(0) cell's row carries (as inference_<key>)."""


@dataclass(frozen=True)
class DomainInputs:
    """What every cell of a domain reads: the pipeline's demos, their withheld true actions
    (BC, GAIL and FEM train on them; BCO's inference is scored against them) and the expert's
    and random policy's returns."""

    demos: Demos
    true_actions: DemoActions
    reference: ExpertReference


def pre_demo(settings: dict[str, Any], inputs: DomainInputs) -> PreDemo:
    """BCO(0)'s pre-demonstration steps (`bco explore`, `bco fit-inverse-model`) with a cell's
    settings (an auto exploration chooses itself by the cell's demos)."""
    inverse_model = InverseModelSettings(**settings["inverse_model"])
    # A cell's settings leave a fixed strategy out (bco.sweeps.grid: the keys it always had).
    exploration = ExploreSettings(**{"strategy": EXPLORE_FIXED, **settings["explore"]})
    return bco0.pre_demonstration(
        EnvSpec(settings["env_id"], settings["env_kwargs"]),
        exploration,
        inverse_model,
        demos=inputs.demos.first_episodes(settings["demos_used"]),
    )


def run_cell(
    plan: CellPlan, inputs: DomainInputs, pre: PreDemo | None, model_hash: ModelHash
) -> dict[str, Any]:
    """The cell's result row: its final evaluation, interaction counts and what it ran."""
    started = time.perf_counter()
    s = plan.settings
    demos = inputs.demos.first_episodes(plan.cell.demos)
    method = plan.cell.method
    if method == BCO0:
        assert pre is not None
        row = _bco0(s, demos, inputs, pre)
    elif method == BC:
        row = _bc(s, demos, inputs)
    elif method == BCO_ALPHA:
        assert pre is not None
        row = _bco_alpha(s, demos, inputs, pre, model_hash)
    elif method in ADVERSARIAL:
        row = _adversarial(method, s, demos, inputs)
    else:  # the params schema admits no other method
        raise AssertionError(method)
    return {
        **dataclasses.asdict(plan.cell),
        **row,
        "cell": plan.key,
        "seconds": round(time.perf_counter() - started, 3),
    }


def _evaluated(policy: Model, s: dict[str, Any], reference: ExpertReference) -> dict[str, Any]:
    _, result = evaluate(policy, EvaluateSettings(**s["evaluate"]), reference, workers=1)
    return {
        "normalized_score": result.normalized_score,
        "mean_return": result.mean_return,
        "stderr_return": result.stderr_return,
        "episodes": result.episodes,
    }


def _bco0(s: dict[str, Any], demos: Demos, inputs: DomainInputs, pre: PreDemo) -> dict[str, Any]:
    run = bco0.post_demonstration(pre, demos, PolicySettings(**s["policy"]))
    inferred, policy = run.inferred, run.policy
    score = score_inferred_actions(inferred, inputs.true_actions)
    quality = {k: score[k] for k in INFERENCE_KEYS if k in score}
    quality.update(
        exploration_coverage(pre.inverse_model, pre.transitions, inferred.obs, inferred.next_obs)
    )
    row = {
        **_evaluated(policy, s, inputs.reference),
        "pre_demo_interactions": len(pre.transitions),
        "post_demo_interactions": 0,
        **{f"inference_{k}": v for k, v in quality.items()},
    }
    if "chosen" in pre.transitions.meta:  # an auto exploration: what it chose
        row["exploration_chosen"] = pre.transitions.meta["chosen"]
    return row


def _bc(s: dict[str, Any], demos: Demos, inputs: DomainInputs) -> dict[str, Any]:
    from bco.baselines.bc import behavioral_cloning_baseline

    p = PolicySettings(**s["policy"])
    policy, _ = behavioral_cloning_baseline(
        demos, inputs.true_actions, arch=Architecture.of(p), config=TrainConfig.of(p), seed=p.seed
    )
    return {
        **_evaluated(policy, s, inputs.reference),
        "pre_demo_interactions": 0,
        "post_demo_interactions": 0,
    }


def _bco_alpha(
    s: dict[str, Any], demos: Demos, inputs: DomainInputs, pre: PreDemo, model_hash: ModelHash
) -> dict[str, Any]:
    from bco.stages.bco_alpha import BcoAlphaRun, run_bco_alpha, summarize

    settings = BcoAlphaRun(
        loop=BcoAlphaSettings(**{**s["bco_alpha"], "alpha": s["alpha"]}),
        final=EvaluateSettings(**s["evaluate"]),
        policy=PolicySettings(**s["policy"]),
        inverse_model=InverseModelSettings(**s["inverse_model"]),
    )
    result = run_bco_alpha(
        pre.transitions,
        pre.inverse_model,
        demos,
        reference=inputs.reference,
        settings=settings,
        model_hash=model_hash,
        workers=1,
    )
    m = summarize(result, demos, settings=settings, reference=inputs.reference, workers=1)
    return {
        "normalized_score": m.normalized_score,
        "mean_return": m.mean_return,
        "stderr_return": m.stderr_return,
        "episodes": m.episodes,
        "pre_demo_interactions": m.pre_demo_interactions,
        "post_demo_interactions": m.post_demo_interactions,
        "post_demo_interactions_to_best": m.post_demo_interactions_to_best,
        "total_interactions": m.total_interactions,
        "bco0_normalized_score": m.bco0_normalized_score,
        "best_iteration": m.best_iteration,
        "iterations": m.iterations,
    }


def _adversarial(
    method: str, s: dict[str, Any], demos: Demos, inputs: DomainInputs
) -> dict[str, Any]:
    from bco.baselines.adversarial import NEEDS_ACTIONS, AdversarialRun, train_adversarial

    run = AdversarialRun.of(method, AdversarialSettings(**s["adversarial"]), demos.env.obs_dim)
    policy, result = train_adversarial(
        run,
        demos,
        inputs.true_actions if NEEDS_ACTIONS[method] else None,
        hyperparams=s["generator"],
        reference=inputs.reference,
    )
    return {
        **_evaluated(policy, s, inputs.reference),
        "pre_demo_interactions": 0,
        "post_demo_interactions": int(result.metrics["post_demo_interactions"]),
    }
