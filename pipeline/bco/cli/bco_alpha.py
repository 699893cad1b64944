"""`bco bco-alpha`: BCO(alpha) from BCO(0)'s artifacts, writing the run folder and its metrics."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from bco import io, layout
from bco.cli.app import app
from bco.cli.common import (
    DemoEpisodesOpt,
    ExpertSummaryOpt,
    WorkersOpt,
    acting_model,
    reference_for,
    score_line,
    wrote,
)
from bco.cli.options import beside, command_options
from bco.cli.ui import info, progress_bar
from bco.errors import BcoError
from bco.models import ROLE_INVERSE_MODEL, ROLE_POLICY, Model
from bco.settings import (
    BcoAlphaSettings,
    EvaluateSettings,
    InverseModelSettings,
    PolicySettings,
    ReferenceSettings,
)
from bco.stages.bco_alpha import BcoAlphaResult, BcoAlphaRun
from bco.types import Demos, Evaluation, ExpertReference, IterationRecord

Bco0PolicyOpt = Annotated[
    Path | None,
    typer.Option(
        "--bco0-policy",
        help="BCO(0)'s policy on the same demos (behavioral-clone's): iteration 0 without "
        "cloning it again [default: cloned here].",
    ),
]
Bco0EvaluationOpt = Annotated[
    Path | None,
    typer.Option(
        "--bco0-evaluation",
        help="That policy's evaluation by the final one's protocol (evaluate's metrics JSON), "
        "reported as BCO(0)'s [default: evaluated here].",
    ),
]


@app.command("bco-alpha")
@command_options("bco-alpha")
def bco_alpha_command(
    exploration: Path = typer.Option(
        layout.DATA / "cartpole" / layout.EXPLORATION,
        help="BCO(0)'s pre-demonstration transitions, I_pre.",
    ),
    inverse_model_file: Path = beside(
        "exploration", layout.INVERSE_MODEL, "BCO(0)'s inverse model", flag="--inverse-model"
    ),
    demos: Path = beside("exploration", layout.DEMOS, "State-only demos"),
    demo_episodes: DemoEpisodesOpt = 0,
    expert_summary: ExpertSummaryOpt = None,
    bco0_policy_file: Bco0PolicyOpt = None,
    bco0_evaluation_file: Bco0EvaluationOpt = None,
    workers: WorkersOpt = 0,
    out: Path | None = typer.Option(
        None, help="Run folder [default: <domain>/bco_alpha/a<alpha>-d<demos>]"
    ),
    metrics_out: Path | None = typer.Option(
        None, help="Metrics JSON [default: <domain>/metrics/bco_alpha/a<alpha>-d<demos>.json]"
    ),
    *,
    bco_alpha: BcoAlphaSettings,
    evaluate: EvaluateSettings,
    policy: PolicySettings,
    inverse_model: InverseModelSettings,
    reference: ReferenceSettings,
) -> None:
    """BCO(alpha): run the policy, refine the inverse model, re-infer, re-clone; keep the best.

    Writes iterations.parquet, the audit file of every iteration under inferred/, policy_best,
    policy_final and the last inverse model into the run folder; a metrics JSON; and the
    iteration table again as <metrics>.iterations.json for `dvc plots`. --bco0-policy and
    --bco0-evaluation reuse BCO(0)'s policy and evaluation (the pipeline passes its own).
    Example: bco bco-alpha --alpha 0.004 --exploration data/mountaincar/exploration.parquet
    """
    from bco.stages.bco_alpha import run_bco_alpha, summarize

    folder = exploration.parent
    t = io.read_transitions(exploration)
    idm = io.read_model(inverse_model_file, role=ROLE_INVERSE_MODEL)
    d = io.read_demos(demos, demo_episodes)
    given_policy, given_evaluation = _bco0_given(bco0_policy_file, bco0_evaluation_file)
    normaliser = _judged_against(d, demos, expert_summary, reference, evaluate, workers)
    settings = BcoAlphaRun(bco_alpha, evaluate, policy, inverse_model)
    alpha = bco_alpha.alpha
    metrics_out = metrics_out or layout.bco_alpha_metrics(folder, alpha, d.n_episodes)
    outputs = io.Outputs(
        metrics_out,
        layout.iterations_plot_file(metrics_out),
        folders=(out or layout.bco_alpha_run(folder, alpha, d.n_episodes),),
    )
    with progress_bar(f"BCO({alpha:g}) {d.env.env_id}", bco_alpha.max_iterations + 1) as advance:
        result = run_bco_alpha(
            t,
            idm,
            d,
            reference=normaliser,
            settings=settings,
            model_hash=io.model_sha256,
            bco0_policy=given_policy,
            workers=workers,
            on_iteration=lambda row: _report(row, advance),
        )
    summary = summarize(
        result,
        d,
        settings=settings,
        reference=normaliser,
        bco0_evaluation=given_evaluation,
        workers=workers,
    )
    labels = normaliser.labels(summary.normalized_score)
    written = _write_run(outputs, result, {**summary.to_dict(), **labels})
    info(
        f"BCO({alpha:g}), {summary.demo_episodes} demos: best iteration {result.best_iteration} "
        f"of {summary.iterations} ({result.stop_reason}); {summary.post_demo_interactions} "
        f"post-demo interactions; {score_line(summary.normalized_score, labels, None)} over "
        f"{evaluate.episodes} episodes"
    )
    wrote(*written)


def _bco0_given(
    policy: Path | None, evaluation: Path | None
) -> tuple[Model | None, Evaluation | None]:
    """BCO(0)'s policy and its evaluation where they are given; an evaluation must be of that
    policy's file."""
    if policy is None:
        if evaluation is not None:
            raise BcoError("--bco0-evaluation needs --bco0-policy: the policy it evaluated")
        return None, None
    model = acting_model(policy)
    if model.role != ROLE_POLICY:
        raise BcoError(f"{policy}: a {model.role}, not a policy cloned by BCO(0)")
    if evaluation is None:
        return model, None
    result, played = io.read_evaluation(evaluation)
    given = io.file_sha256(policy)
    if played != given:
        raise BcoError(
            f"{evaluation}: evaluates the policy with sha256 {played[:12]}..., not {policy} "
            f"({given[:12]}...)"
        )
    return model, result


def _judged_against(
    d: Demos,
    path: Path,
    expert_summary: Path | None,
    reference: ReferenceSettings,
    evaluate: EvaluateSettings,
    workers: int,
) -> ExpertReference:
    """What the iterations are judged and scored by: the expert summary (given, or the
    domain's committed one), else the demonstrator's return; refused when there is neither."""
    normaliser = reference_for(
        d.env,
        expert_summary,
        demos=d,
        reference=reference,
        evaluation=evaluate,
        workers=workers,
        demos_first=False,
    )
    if normaliser is None:
        raise BcoError(
            f"{path}: no return to judge the iterations by: the demos record none and there is "
            "no expert summary; pass --demonstrator-return (params.yaml: "
            "reference.demonstrator_return) or --expert-summary"
        )
    return normaliser


def _report(row: IterationRecord, advance: Callable[[int], None]) -> None:
    advance(1)
    info(
        f"iteration {row.iteration:>3}: {row.post_demo_interactions:>8} post-demo "
        f"interactions, score {row.normalized_score:.3f}, "
        f"{row.changed_share:.1%} of inferred actions changed"
    )


def _write_run(outputs: io.Outputs, result: BcoAlphaResult, metrics: dict[str, Any]) -> list[Path]:
    """The metrics, the iteration table for DVC plots and the run folder (iterations, every
    iteration's audit file, the models): all of them, or none."""
    env = result.final_policy.env
    run_meta = {k: metrics[k] for k in ("alpha", "demo_episodes", "stop_reason")}
    with outputs.staged() as (metrics_tmp, plots_tmp, run):
        io.write_iterations(run / layout.ITERATIONS, env, result.rows, run_meta)
        for audit in result.inferred:
            io.write_inferred(layout.iteration_audit(run, audit.bco_iteration), audit)
        io.write_model(run / layout.POLICY_BEST, result.best_policy)
        io.write_model(run / layout.POLICY_FINAL, result.final_policy)
        io.write_model(run / layout.INVERSE_MODEL_FINAL, result.final_inverse_model)
        io.write_json(plots_tmp, [row.to_dict() for row in result.rows])
        io.write_json(metrics_tmp, metrics)
    folder = outputs.folders[0]
    return [folder, outputs.files[0], outputs.files[1]]
