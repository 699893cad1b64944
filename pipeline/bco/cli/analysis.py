"""Commands that look at finished runs: `score-inference`, `audit`, `report` and `compare`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from bco import io, layout
from bco.cli.app import app
from bco.cli.common import wrote
from bco.cli.options import beside, command_options, metrics_beside
from bco.cli.ui import info
from bco.errors import BcoError
from bco.io import config
from bco.models import ROLE_INVERSE_MODEL
from bco.settings import MANY
from bco.types import InferredActions


@app.command("score-inference")
@command_options("score-inference")
def score_inference(
    inferred: Path = typer.Option(
        layout.DATA / "cartpole" / layout.INFERRED, help="Inferred actions (the audit file)."
    ),
    true_actions: Path = beside("inferred", layout.WITHHELD_ACTIONS, "Withheld true actions"),
    out: Path = metrics_beside("inferred", "inference", "Metrics JSON"),
    exploration: Path | None = typer.Option(
        None, help="Also measure how the exploration covers the demo transitions (its parquet)."
    ),
    model: Path = beside("inferred", layout.INVERSE_MODEL, "The inverse model, with --exploration"),
) -> None:
    """Audit: compare inferred actions with the withheld true ones (never used for learning).

    With --exploration, also the share of demo transitions the exploration covers, in the
    inverse model's input space (coverage) and the median demo transition's distance to the
    nearest explored one (demo_distance, in the exploration's own spacing); `bco audit
    --exploration` also lists an auto exploration's candidates."""
    from bco.analysis.audit import score_inferred_actions

    x, truth = io.read_inferred(inferred), io.read_demo_actions(true_actions)
    outputs = io.Outputs(out)
    metrics = score_inferred_actions(x, truth)
    if exploration is not None:
        metrics.update(_coverage(x, exploration, model))
    with outputs.staged() as (tmp,):
        io.write_json(tmp, metrics)
    if "accuracy" in metrics:
        info(f"inferred actions match the true ones in {metrics['accuracy']:.1%} of transitions")
    else:
        info(f"inferred actions: mean absolute error {metrics['mae']:.4f}")
    wrote(*outputs.paths)


def _coverage(
    x: InferredActions, exploration: Path, model: Path, *, candidates: bool = False
) -> dict[str, Any]:
    """`exploration_coverage` and `exploration_demo_distance` of an audit file's transitions;
    with `candidates`, for an auto exploration also its candidates' scores and the choice it
    made (the audit report's; DVC's metrics files keep numbers only)."""
    from bco.analysis.coverage import exploration_coverage

    idm = io.read_model(model, role=ROLE_INVERSE_MODEL)
    explored = io.read_transitions(exploration)
    covered = exploration_coverage(idm, explored, x.obs, x.next_obs)
    info(f"exploration covers {covered['coverage']:.1%} of the demo transitions")
    out: dict[str, Any] = {f"exploration_{k}": v for k, v in covered.items()}
    if candidates and "candidates" in explored.meta:
        out["exploration_candidates"] = explored.meta["candidates"]
        out["exploration_chosen"] = explored.meta["chosen"]
    return out


@app.command()
def audit(
    inferred: Annotated[Path, typer.Argument(help="An inferred-actions (audit) parquet file.")],
    true_actions: Path | None = typer.Option(
        None,
        help="Withheld true actions [default: the nearest demo_actions.withheld.parquet "
        "in the file's folder or above it]",
    ),
    without_true_actions: bool = typer.Option(
        False, "--without-true-actions", help="Do not look for true actions."
    ),
    least: int = typer.Option(
        10, help="How many least confident transitions to list.", min=0, max=MANY
    ),
    out: Path | None = typer.Option(
        None, help="JSON report [default: audits/<path of the file>.json]"
    ),
    plot: Path | None = typer.Option(None, help="PNG figure [default: beside the JSON report]"),
    no_plot: bool = typer.Option(False, "--no-plot", help="Write the JSON report only."),
    exploration: Path | None = typer.Option(
        None, help="Also measure how this exploration covers the demo transitions (parquet)."
    ),
    model: Path | None = typer.Option(
        None, help="The inverse model, with --exploration [default: the nearest one]"
    ),
) -> None:
    """Audit inferred demo actions: confidence, least confident transitions, per-episode summary,
    and accuracy or error against the withheld true actions where they exist.

    Example: bco audit data/mountaincar/bco_alpha/a0.01-d10/inferred/iteration-039.parquet
    """
    from rich.console import Console

    from bco.analysis.audit import audit_inferred_actions, audit_tables
    from bco.analysis.plots import audit_figure

    x = io.read_inferred(inferred)
    if true_actions is not None and without_true_actions:
        raise BcoError("--true-actions and --without-true-actions contradict: give one of them")
    if true_actions is None and not without_true_actions:
        true_actions = io.nearest(inferred.parent, layout.WITHHELD_ACTIONS)
    truth = io.read_demo_actions(true_actions) if true_actions else None
    if plot is not None and no_plot:
        raise BcoError("--plot and --no-plot contradict: give one of them")
    out = out or layout.audit_report(inferred)
    outputs = io.Outputs(out, *([] if no_plot else [plot or out.with_suffix(".png")]))
    report = audit_inferred_actions(x, truth, least)
    if exploration is not None:
        idm = model or io.nearest(inferred.parent, layout.INVERSE_MODEL)
        if idm is None:
            raise BcoError(f"no {layout.INVERSE_MODEL} near {inferred}: pass --model")
        report.update(_coverage(x, exploration, idm, candidates=True))
    report["inferred_file"] = str(inferred)
    report["true_actions_file"] = str(true_actions) if true_actions else None
    console = Console()  # the report is this command's output: stdout, unlike progress messages
    for table in audit_tables(report, f"{inferred} ({x.env.env_id}, iteration {x.bco_iteration})"):
        console.print(table)
    with outputs.staged() as tmps:
        io.write_json(tmps[0], report)
        if not no_plot:
            io.write_png(tmps[1], audit_figure(report))
    wrote(*outputs.paths)


@app.command()
def report(
    data: Path = typer.Option(layout.DATA, help="Folder holding data/<domain>/metrics."),
    params: Path = typer.Option(layout.PARAMS, help="Params file, for each domain's demo count."),
    out_dir: Path | None = typer.Option(
        None, help="Write results.md, figures/*.png and plots/*.json here (e.g. reports)."
    ),
) -> None:
    """Results from the metrics: every method's score and interactions, the paper's claims,
    seed sweeps and Table 1 as markdown; with --out-dir also the figures and DVC plot data."""
    from bco.analysis import report as rep
    from bco.io.results import read_metrics_tree

    demos_used = _demos_used(params)
    tree = read_metrics_tree(data)
    results = rep.collect(tree, demos_used)
    table1 = rep.table1_markdown(tree)
    if not results and not table1:
        raise BcoError(f"{data}: no metrics found (run `dvc repro` first)")
    text = rep.report_markdown(results, table1)
    files: dict[Path, Any] = {}
    if out_dir is not None:
        from bco.analysis.plots import report_files

        files.update({out_dir / name: v for name, v in report_files(text, results).items()})
    outputs = io.Outputs(*files)
    typer.echo(text)
    with outputs.staged() as tmps:
        for tmp, (name, value) in zip(tmps, files.items(), strict=True):
            io.write_output(tmp, value, name)
    wrote(*outputs.paths)


@app.command()
def compare(
    data: Path = typer.Option(layout.DATA, help="Folder holding the run's data/<domain>/metrics."),
    sweeps: Path | None = typer.Option(
        None, help="The seed sweeps to compare with [default: <data>/sweeps]."
    ),
    params: Path = typer.Option(layout.PARAMS, help="Params file, for each domain's demo count."),
    out: Path | None = typer.Option(None, help="Also write the comparison as JSON."),
    strict: bool = typer.Option(
        False,
        help="Exit with status 1 when a score of the tool's pipeline (dvc repro: BCO(0), BC, "
        "BCO(alpha)) lies outside its seeds' range; the study's (dvc repro -P) are shown apart.",
    ),
) -> None:
    """A run's scores against the committed seed sweeps, per domain and method: whether each
    lies within the range of the sweep's seeds.

    Run it after `dvc repro` on your machine. Results differ across CPUs in the last float
    digits, so a rerun is judged by the spread of the seeds, not by equality. The study's
    baselines (GAIL, GAIfO, FEM) come from `dvc repro -P`, which a plain `dvc repro` does not
    rerun: their rows are a table of their own, and --strict does not judge them."""
    import dataclasses

    from rich.console import Console

    from bco.analysis import report as rep
    from bco.analysis.compare import (
        STUDY,
        TOOL,
        WITHIN,
        Comparison,
        compare_with_sweeps,
        comparison_table,
    )
    from bco.io.results import read_metrics_tree

    sweeps = sweeps if sweeps is not None else data / "sweeps"
    if not sweeps.is_dir():
        raise BcoError(f"{sweeps}: no sweeps folder (the committed one is data/sweeps)")
    demos_used = _demos_used(params)
    rows = compare_with_sweeps(rep.collect(read_metrics_tree(data, sweeps), demos_used))
    if not rows:
        raise BcoError(f"{data}: no run metrics that {sweeps} has seeds for (run `dvc repro`)")
    titles = {
        TOOL: f"the tool's runs (dvc repro) against the seed sweeps ({sweeps})",
        STUDY: f"the study's runs (dvc repro -P) against the seed sweeps ({sweeps})",
    }
    outside: dict[str, list[Comparison]] = {}
    for pipeline, title in titles.items():
        shown = [c for c in rows if c.pipeline == pipeline]
        if not shown:
            continue
        # the command's result: on stdout, like `bco report`'s tables
        Console().print(comparison_table(shown, title))
        outside[pipeline] = [c for c in shown if c.verdict != WITHIN]
        within = len(shown) - len(outside[pipeline])
        info(f"{pipeline}: {within} of {len(shown)} scores lie within their seeds' range")
    if out is not None:
        outputs = io.Outputs(out)
        with outputs.staged() as (tmp,):
            io.write_json(tmp, [dataclasses.asdict(c) for c in rows])
        wrote(*outputs.paths)
    if strict and outside.get(TOOL):
        raise typer.Exit(1)


def _demos_used(params: Path) -> dict[str, int]:
    """Each domain's demo count from the params file, whose written keys are checked first (an
    unknown key there would otherwise pass unnoticed); none without the file."""
    return config.demos_used(config.check_written_keys(params)) if params.is_file() else {}
