"""`bco improve`: BCO(alpha) from BCO(0)'s artifacts, writing the run folder and its metrics."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from bco import io, layout
from bco.cli.app import app
from bco.cli.common import (
    ALPHA,
    LEARNING_RATE,
    TRAIN,
    DemoEpisodesOpt,
    DropFractionOpt,
    ExpertSummaryOpt,
    Training,
    WeightingOpt,
    WorkersOpt,
    doc,
    finite,
    option,
    reference_for,
    train_config,
    training_options,
    wrote,
)
from bco.cli.ui import info, progress_bar
from bco.limits import BATCH_MAX, BIG, MANY, SEED_MAX
from bco.models import ROLE_INVERSE_MODEL
from bco.stages.clone import DROP_FRACTION, WEIGHTING
from bco.stages.improve import ImproveResult, ImproveSettings, ImproveTraining
from bco.types import IterationRecord

S = ImproveSettings


def _opt(name: str, **bounds: Any) -> Any:
    return option(S, name, **bounds)


ExplorationOpt = Annotated[
    Path, typer.Option(help="BCO(0)'s pre-demonstration transitions, I_pre.")
]
IdmOpt = Annotated[
    Path | None, typer.Option(help="BCO(0)'s inverse model [default: beside --exploration]")
]
DemosOpt = Annotated[
    Path | None, typer.Option(help="State-only demos [default: beside --exploration]")
]
BudgetOpt = Annotated[
    int, typer.Option(help="Post-demo interaction budget; 0 = none.", min=0, max=BIG)
]
TargetOpt = Annotated[
    float,
    typer.Option(
        help="Stop once an iteration scores this (normalized); 0 = never.", callback=finite()
    ),
]
IdmLrOpt = Annotated[
    float, typer.Option(help="Adam learning rate of the IDM refits.", callback=LEARNING_RATE)
]
IdmBatchOpt = Annotated[
    int, typer.Option(help="Minibatch size of the IDM refits.", min=1, max=BATCH_MAX)
]
RunOpt = Annotated[
    Path | None, typer.Option(help="Run folder [default: <domain>/bco_alpha/a<alpha>-d<demos>]")
]
MetricsOpt = Annotated[
    Path | None,
    typer.Option(help="Metrics JSON [default: <domain>/metrics/bco_alpha/a<alpha>-d<demos>.json]"),
]

RefitSamplesOpt = Annotated[
    int, typer.Option(help=doc(S, "refit_samples") + " 0: every sample.", min=0, max=BIG)
]


@app.command()
@training_options(patience="policy_patience")
def improve(
    alpha: Annotated[float, _opt("alpha", callback=ALPHA)] = S.alpha,
    exploration: ExplorationOpt = layout.DATA / "cartpole" / layout.EXPLORATION,
    inverse_model: IdmOpt = None,
    demos: DemosOpt = None,
    demo_episodes: DemoEpisodesOpt = 0,
    expert_summary: ExpertSummaryOpt = None,
    max_iterations: Annotated[int, _opt("max_iterations", min=1, max=MANY)] = S.max_iterations,
    patience: Annotated[int, _opt("patience", min=1, max=MANY)] = S.patience,
    max_post_interactions: BudgetOpt = 0,
    target_score: TargetOpt = 0.0,
    eval_episodes: Annotated[int, _opt("eval_episodes", min=1, max=MANY)] = S.eval_episodes,
    judge: Annotated[str, _opt("judge")] = S.judge,
    final_episodes: Annotated[int, _opt("final_episodes", min=1, max=MANY)] = S.final_episodes,
    final_seed: Annotated[int, _opt("final_seed", min=0, max=SEED_MAX)] = S.final_seed,
    idm_lr: IdmLrOpt = TRAIN.learning_rate,
    idm_batch_size: IdmBatchOpt = TRAIN.batch_size,
    refit_max_epochs: Annotated[
        int, _opt("refit_max_epochs", min=1, max=MANY)
    ] = S.refit_max_epochs,
    refit_patience: Annotated[int, _opt("refit_patience", min=1, max=MANY)] = S.refit_patience,
    refit_samples: RefitSamplesOpt = 0,
    weighting: WeightingOpt = WEIGHTING,
    drop_fraction: DropFractionOpt = DROP_FRACTION,
    workers: WorkersOpt = 0,
    out: RunOpt = None,
    metrics_out: MetricsOpt = None,
    *,
    training: Training,
) -> None:
    """BCO(alpha): run the policy, refine the inverse model, re-infer, re-clone; keep the best.

    Writes iterations.parquet, the audit file of every iteration under inferred/, policy_best,
    policy_final and the last inverse model into the run folder; a metrics JSON; and the
    iteration table again as <metrics>.iterations.json for `dvc plots`.
    Example: bco improve --alpha 0.004 --exploration data/mountaincar/exploration.parquet
    """
    from bco.stages.improve import improve as run
    from bco.stages.improve import summarize

    folder = exploration.parent
    t = io.read_transitions(exploration)
    idm = io.read_model(inverse_model or folder / layout.INVERSE_MODEL, role=ROLE_INVERSE_MODEL)
    d = io.read_demos(demos or folder / layout.DEMOS)
    d = d.first_episodes(demo_episodes) if demo_episodes else d
    reference = reference_for(d.env, expert_summary)
    settings = ImproveSettings(
        alpha=alpha, max_iterations=max_iterations, patience=patience,
        max_post_interactions=max_post_interactions or None, target_score=target_score or None,
        eval_episodes=eval_episodes, judge=judge, final_episodes=final_episodes,
        final_seed=final_seed,
        refit_max_epochs=refit_max_epochs, refit_patience=refit_patience,
        refit_samples=refit_samples or None, seed=training.seed,
    )  # fmt: skip
    val = training.config.val_fraction
    idm_refit = train_config(idm_lr, idm_batch_size, refit_max_epochs, refit_patience, val)
    plan = ImproveTraining(training.arch, training.config, idm_refit, weighting, drop_fraction)
    metrics_out = metrics_out or layout.bco_alpha_metrics(folder, alpha, d.n_episodes)
    outputs = io.Outputs(
        metrics_out,
        layout.iterations_plot_file(metrics_out),
        folders=(out or layout.bco_alpha_run(folder, alpha, d.n_episodes),),
    )
    with progress_bar(f"BCO({alpha:g}) {d.env.env_id}", max_iterations + 1) as advance:
        result = run(
            t, idm, d, reference=reference, settings=settings, training=plan,
            model_hash=io.model_sha256, workers=workers,
            on_iteration=lambda row: _report(row, advance),
        )  # fmt: skip
    summary = summarize(result, d, settings=settings, reference=reference, workers=workers)
    written = _write_run(outputs, result, {**summary.to_dict(), **_labels(plan)})
    info(
        f"BCO({alpha:g}), {summary.demo_episodes} demos: best iteration {result.best_iteration} "
        f"of {summary.iterations} ({result.stop_reason}); {summary.post_demo_interactions} "
        f"post-demo interactions; normalized score {summary.normalized_score:.3f} over "
        f"{final_episodes} episodes"
    )
    wrote(*written)


def _report(row: IterationRecord, advance: Callable[[int], None]) -> None:
    advance(1)
    info(
        f"iteration {row.iteration:>3}: {row.post_demo_interactions:>8} post-demo "
        f"interactions, score {row.normalized_score:.3f}, "
        f"{row.changed_share:.1%} of inferred actions changed"
    )


def _labels(plan: ImproveTraining) -> dict[str, Any]:
    """How the inferred labels counted in every iteration's cloning (as policy.json says)."""
    labels: dict[str, Any] = {"weighting": plan.weighting}
    if plan.weighting == "drop":
        labels["drop_fraction"] = plan.drop_fraction
    return labels


def _write_run(outputs: io.Outputs, result: ImproveResult, metrics: dict[str, Any]) -> list[Path]:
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
