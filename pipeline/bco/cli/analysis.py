"""Commands that look at finished runs: `score-inference`, `audit`, `report` and `compare`."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from bco import config, io, layout
from bco.cli.app import app
from bco.cli.common import (
    wrote,
)
from bco.cli.ui import info
from bco.errors import BcoError
from bco.settings import MANY


@app.command("score-inference")
def score_inference(
    inferred: Annotated[Path, typer.Option(help="Inferred actions (the audit file).")] = layout.DATA
    / "cartpole"
    / layout.INFERRED,
    true_actions: Annotated[
        Path | None,
        typer.Option(help="Withheld true actions [default: beside, demo_actions.withheld.parquet]"),
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Metrics JSON [default: <folder>/metrics/inference.json]")
    ] = None,
) -> None:
    """Audit: compare inferred actions with the withheld true ones (never used for learning)."""
    from bco.analysis.audit import score_inferred_actions

    true_actions = true_actions or inferred.parent / layout.WITHHELD_ACTIONS
    x, truth = io.read_inferred(inferred), io.read_demo_actions(true_actions)
    outputs = io.Outputs(out or layout.metrics_file(inferred.parent, "inference"))
    metrics = score_inferred_actions(x, truth)
    with outputs.staged() as (tmp,):
        io.write_json(tmp, metrics)
    if "accuracy" in metrics:
        info(f"inferred actions match the true ones in {metrics['accuracy']:.1%} of transitions")
    else:
        info(f"inferred actions: mean absolute error {metrics['mae']:.4f}")
    wrote(*outputs.paths)


@app.command()
def audit(
    inferred: Annotated[Path, typer.Argument(help="An inferred-actions (audit) parquet file.")],
    true_actions: Annotated[
        Path | None,
        typer.Option(
            help="Withheld true actions [default: the nearest demo_actions.withheld.parquet "
            "in the file's folder or above it]"
        ),
    ] = None,
    without_true_actions: Annotated[
        bool, typer.Option("--without-true-actions", help="Do not look for true actions.")
    ] = False,
    least: Annotated[
        int, typer.Option(help="How many least confident transitions to list.", min=0, max=MANY)
    ] = 10,
    out: Annotated[
        Path | None, typer.Option(help="JSON report [default: audits/<path of the file>.json]")
    ] = None,
    plot: Annotated[
        Path | None, typer.Option(help="PNG figure [default: beside the JSON report]")
    ] = None,
) -> None:
    """Audit inferred demo actions: confidence, least confident transitions, per-episode summary,
    and accuracy or error against the withheld true actions where they exist.

    Example: bco audit data/mountaincar/bco_alpha/a0.01-d10/inferred/iteration-039.parquet
    """
    from rich.console import Console

    from bco.analysis.audit import audit_inferred_actions, audit_tables
    from bco.analysis.plots import audit_figure

    x = io.read_inferred(inferred)
    if true_actions is None and not without_true_actions:
        true_actions = io.nearest(inferred.parent, layout.WITHHELD_ACTIONS)
    truth = io.read_demo_actions(true_actions) if true_actions else None
    out = out or layout.audit_report(inferred)
    outputs = io.Outputs(out, plot or out.with_suffix(".png"))
    report = audit_inferred_actions(x, truth, least)
    report["inferred_file"] = str(inferred)
    report["true_actions_file"] = str(true_actions) if true_actions else None
    console = Console()  # the report is this command's output: stdout, unlike progress messages
    for table in audit_tables(report, f"{inferred} ({x.env.env_id}, iteration {x.bco_iteration})"):
        console.print(table)
    figure = audit_figure(report)
    with outputs.staged() as (json_tmp, png_tmp):
        io.write_json(json_tmp, report)
        io.write_png(png_tmp, figure)
    wrote(*outputs.paths)


@app.command()
def report(
    data: Annotated[Path, typer.Option(help="Folder holding data/<domain>/metrics.")] = layout.DATA,
    params: Annotated[
        Path, typer.Option(help="Params file, for each domain's demo count.")
    ] = layout.PARAMS,
    out_dir: Annotated[
        Path | None,
        typer.Option(help="Write results.md, figures/*.png and plots/*.json here (e.g. reports)."),
    ] = None,
    readme: Annotated[
        Path | None,
        typer.Option(help="Also put the tables between the report markers of this markdown file."),
    ] = None,
) -> None:
    """Results from the metrics: every method's score and interactions, the paper's claims,
    seed sweeps and Table 1 as markdown; with --out-dir also the figures and DVC plot data."""
    from bco.analysis import report as rep
    from bco.io.results import read_metrics_tree

    demos_used = config.demos_used(config.load_params(params)) if params.is_file() else {}
    tree = read_metrics_tree(data)
    results = rep.collect(tree, demos_used)
    table1 = rep.table1_markdown(tree)
    if not results and not table1:
        raise BcoError(f"{data}: no metrics found (run `dvc repro` first)")
    text = rep.report_markdown(results, table1)
    writers: dict[Path, Callable[[Path], None]] = {}
    if readme is not None:
        body = rep.with_report(io.read_text(readme, "markdown", rewritten=True), text, str(readme))
        writers[readme] = lambda tmp: io.write_text(tmp, body)
    if out_dir is not None:
        writers.update(_report_files(out_dir, text, results))
    outputs = io.Outputs(*writers)
    typer.echo(text)
    with outputs.staged() as tmps:
        for tmp, write in zip(tmps, writers.values(), strict=True):
            write(tmp)
    wrote(*outputs.paths)


@app.command()
def compare(
    data: Annotated[
        Path, typer.Option(help="Folder holding the run's data/<domain>/metrics.")
    ] = layout.DATA,
    sweeps: Annotated[
        Path | None, typer.Option(help="The seed sweeps to compare with [default: <data>/sweeps].")
    ] = None,
    params: Annotated[
        Path, typer.Option(help="Params file, for each domain's demo count.")
    ] = layout.PARAMS,
    out: Annotated[Path | None, typer.Option(help="Also write the comparison as JSON.")] = None,
    strict: Annotated[
        bool, typer.Option(help="Exit with status 1 when a score lies outside its seeds' range.")
    ] = False,
) -> None:
    """A run's scores (e.g. after `dvc repro` on your machine) against the committed seed
    sweeps: per domain and method, whether the run lies within the range of the sweep's seeds.
    Results differ across CPUs in the last float digits, so a rerun is judged by the spread."""
    import dataclasses

    from rich.console import Console
    from rich.table import Table

    from bco.analysis import report as rep
    from bco.analysis.compare import WITHIN, compare_with_sweeps
    from bco.io.results import read_metrics_tree

    sweeps = sweeps if sweeps is not None else data / "sweeps"
    if not sweeps.is_dir():
        raise BcoError(f"{sweeps}: no sweeps folder (the committed one is data/sweeps)")
    demos_used = config.demos_used(config.load_params(params)) if params.is_file() else {}
    rows = compare_with_sweeps(rep.collect(read_metrics_tree(data, sweeps), demos_used))
    if not rows:
        raise BcoError(f"{data}: no run metrics that {sweeps} has seeds for (run `dvc repro`)")
    table = Table(title=f"this run against the seed sweeps ({sweeps})")
    columns = ("domain", "method", "demos", "this run", "seeds", "seeds' range", "s.d.", "verdict")
    for column in columns:
        table.add_column(column)
    for c in rows:
        away = c.sds_from_mean
        table.add_row(
            c.domain,
            c.method,
            str(c.demos),
            f"{c.run:.3f}",
            str(c.seeds),
            f"{c.seed_min:.3f}-{c.seed_max:.3f}",
            f"{away:+.1f}" if away is not None else "-",
            c.verdict,
        )
    Console().print(table)  # the command's result: on stdout, like `bco report`'s tables
    outside = [c for c in rows if c.verdict != WITHIN]
    info(f"{len(rows) - len(outside)} of {len(rows)} scores lie within their seeds' range")
    if out is not None:
        outputs = io.Outputs(out)
        with outputs.staged() as (tmp,):
            io.write_json(tmp, [dataclasses.asdict(c) for c in rows])
        wrote(*outputs.paths)
    if strict and outside:
        raise typer.Exit(1)


def _report_files(out_dir: Path, text: str, results: dict) -> dict[Path, Callable[[Path], None]]:
    """results.md, the DVC plot tables and the figures, each with the call that writes it."""
    from bco.analysis import plots
    from bco.analysis.report import plot_rows

    files: dict[Path, Callable[[Path], None]] = {
        out_dir / "results.md": lambda tmp: io.write_text(tmp, text + "\n")
    }
    rows = plot_rows(results)
    for name, table in rows.items():
        files[out_dir / "plots" / f"{name}.json"] = functools.partial(_json, table)
    if not results:
        return files
    env_ids = {k: r.env_id for k, r in results.items()}
    drawn = {
        "interactions": plots.interactions_figure(results),
        "demos": plots.demos_figure(rows["by_demos"], env_ids),
        "bco_alpha": plots.alpha_figure(results),
    }
    for name, fig in drawn.items():
        if fig is not None:
            files[out_dir / "figures" / f"{name}.png"] = functools.partial(_png, fig)
    return files


def _json(table: Any, tmp: Path) -> None:
    io.write_json(tmp, table)


def _png(fig: Any, tmp: Path) -> None:
    io.write_png(tmp, fig)
