"""`bco sweep`: the study's seed sweeps as Ray tasks, resumable, on this machine or a cluster."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from bco import io, layout, pipelines
from bco.cli.app import app
from bco.cli.common import wrote
from bco.cli.ui import info, sweep_progress
from bco.errors import BcoError
from bco.settings import MANY, SWEPT_METHODS

if TYPE_CHECKING:
    from bco.io.sweeps import CellStore
    from bco.sweeps.cells import DomainInputs
    from bco.sweeps.grid import CellPlan

SCRATCH = Path(tempfile.gettempdir()) / "bco-sweep"


def _names(text: str | None) -> list[str] | None:
    return [n.strip() for n in text.split(",") if n.strip()] if text else None


@app.command()
def sweep(
    params: Path = typer.Option(layout.PARAMS, help="The tool's params file."),
    study: Path = typer.Option(
        Path(pipelines.STUDY_PARAMS),
        help="The study's params file; its `sweep:` block is the grid.",
    ),
    data: Path = typer.Option(
        layout.DATA, help="Data folder: <domain>/demos.parquet, experts/<domain>/."
    ),
    out: Path = typer.Option(
        layout.DATA / "sweeps", help="Sweep folder: cells/ (finished cells) and <domain>.json."
    ),
    domains: str | None = typer.Option(None, help="Only these domains, e.g. cartpole."),
    methods: str | None = typer.Option(
        None, help=f"Only these methods ({','.join(SWEPT_METHODS)})."
    ),
    seeds: int | None = typer.Option(
        None, help="Seeds 0..N-1 instead of the grid's.", min=1, max=MANY
    ),
    address: str | None = typer.Option(
        None, help="A running Ray cluster (ray://host:10001 or host:6379)."
    ),
    num_cpus: int | None = typer.Option(
        None, help="CPUs of the local Ray instance (default: every CPU).", min=1
    ),
    retries: int = typer.Option(3, help="Reruns of a cell whose worker died.", min=0, max=100),
    scratch: Path = typer.Option(
        SCRATCH, help="Each cell's scratch folder goes under this (on its node)."
    ),
    dry_run: bool = typer.Option(False, help="Print the plan, run nothing."),
    prune: bool = typer.Option(
        False,
        help="After a complete sweep, delete the stored cells the grid no longer has (other "
        "code, settings or inputs); with --dry-run, count them. Whole grid only.",
    ),
) -> None:
    """Run the study's seed sweeps: every cell of the grid in paper/params.yaml `sweep:`
    (domain x method x demo count x alpha x seed) as a Ray task.

    A finished cell is stored under --out/cells/ by the hash of its settings, inputs and code,
    so a rerun runs only what is missing or changed. Writes --out/<domain>.json (every seed's
    row, and mean and standard error per setting) for the report. On a cluster, install bco on
    every node and pass --address.

    Example: bco sweep --domains cartpole --methods bco0,bc --seeds 20
    """
    from bco.io.sweeps import CellStore

    if address and not dry_run:
        from bco.sweeps.driver import check_address

        check_address(address)  # before reading the inputs and planning
    if prune and (domains or methods or seeds):
        raise BcoError("--prune keeps the whole grid's cells: drop --domains, --methods, --seeds")
    plans, inputs, code = _plan(params, study, data, _names(domains), _names(methods), seeds)
    store = CellStore(out, code)
    finished = store.finished([(p.cell.domain, p.key) for p in plans])
    todo = [p for p in plans if p.key not in finished]
    if todo and not dry_run:
        _require_ray()
    info(f"{len(plans)} cells: {len(finished)} finished, {len(todo)} to run")
    stale = store.stale({p.key for p in plans}) if prune else []
    if dry_run:
        for plan in todo:
            typer.echo(plan.cell.label)
        if prune:
            info(f"{len(stale)} stored cells are not in the grid: --prune would delete them")
        return
    rows = dict(finished)
    try:
        if todo:
            ray = {"address": address, "num_cpus": num_cpus, "retries": retries}
            _run(todo, inputs, store, rows, **ray, scratch=scratch)
    finally:
        wrote(*_write_sweeps(out, plans, rows))
    store.delete(stale)  # reached only when every cell finished
    if prune:
        info(f"deleted {len(stale)} stored cells the grid no longer has")


def _plan(
    params: Path,
    study: Path,
    data: Path,
    domains: list[str] | None,
    methods: list[str] | None,
    seeds: int | None,
) -> tuple[list[CellPlan], dict[str, DomainInputs], str]:
    """The cells to sweep, each domain's inputs, and the code version keying the cells."""
    from bco.io import config
    from bco.io import sweeps as store_io
    from bco.sweeps import grid
    from bco.sweeps.cells import DomainInputs

    checked = config.check_params(params)
    studied = config.check_study(study, checked)
    if studied.sweep is None:
        raise BcoError(f"{study}: no `sweep:` block, so no grid to run")
    for name in methods or []:
        if name not in SWEPT_METHODS:
            known = ",".join(SWEPT_METHODS)
            raise BcoError(f"--methods: unknown method {name!r}; choose from {known}")
    swept = [d for d in studied.sweep.domains if not domains or d in domains]
    inputs, digests = {}, {}
    for d in swept:
        demos, actions, reference, hashes = store_io.read_domain_inputs(data, d)
        inputs[d], digests[d] = DomainInputs(demos, actions, reference), grid.digest(hashes)
    code = store_io.code_version()
    plans = grid.expand(
        checked,
        studied,
        inputs=digests,
        code=code,
        adversarial_code=store_io.code_version(adversarial=True),
        domains=domains,
        methods=methods,
        seeds=seeds,
    )
    return plans, inputs, code


def _write_sweeps(out: Path, plans: list[CellPlan], rows: dict[str, dict[str, Any]]) -> list[Path]:
    """Each swept domain's file: its finished cells' rows (and earlier sweeps' rows of methods
    this grid does not sweep), with mean and standard error over seeds."""
    from bco.analysis.sweeps import aggregate_sweep, merge_runs
    from bco.io.sweeps import read_domain_sweep, write_domain_sweep

    written = []
    for domain in dict.fromkeys(p.cell.domain for p in plans):
        new = [rows[p.key] for p in plans if p.cell.domain == domain and p.key in rows]
        earlier = read_domain_sweep(out, domain)
        if not new and not earlier:
            continue  # nothing finished, nothing to keep: no empty file
        runs = merge_runs(earlier, new)
        written.append(write_domain_sweep(out, domain, runs, aggregate_sweep(runs)))
    return written


def _run(
    todo: list[CellPlan],
    inputs: dict[str, DomainInputs],
    store: CellStore,
    rows: dict[str, dict[str, Any]],
    *,
    address: str | None,
    num_cpus: int | None,
    retries: int,
    scratch: Path,
) -> None:
    """Connect to Ray, run the cells with a progress bar, store each as it finishes."""
    from bco.io.sweeps import Scratch
    from bco.sweeps import driver

    resources = driver.connect(address, num_cpus)
    info(f"Ray: {int(resources.get('CPU', 0))} CPUs on {len(_nodes())} nodes")

    def save(plan: CellPlan, row: dict[str, Any]) -> None:
        store.save(plan.cell.domain, plan.key, row, plan.settings, plan.code)
        rows[plan.key] = row

    started = time.perf_counter()
    with sweep_progress(len(todo)) as update:
        outcome = driver.run_sweep(
            todo,
            inputs,
            save=save,
            scratch=Scratch(str(scratch)),
            model_hash=io.model_sha256,
            retries=retries,
            progress=lambda p: update(p.done, p.failed, p.running),
        )
    hours = (time.perf_counter() - started) / 3600
    info(
        f"{len(outcome.rows)} cells finished, {len(outcome.failures)} failed in "
        f"{hours * 60:.1f} min ({len(outcome.rows) / hours:.0f} cells/hour)"
    )
    for failure in outcome.failures:
        info(f"failed: {failure.plan.cell.label}: {failure.message}")
    if outcome.failures:
        raise BcoError(
            f"{len(outcome.failures)} of {len(todo)} cells failed (listed above); the others are "
            "stored: fix the settings and rerun to run only those"
        )


def _require_ray() -> None:
    """Ray is an extra (most users never sweep): its absence is one line, not a traceback."""
    try:
        import ray  # noqa: F401
    except ImportError:
        raise BcoError(
            "bco sweep runs its cells on Ray, which is not installed: pip install 'bco[sweep]'"
        ) from None


def _nodes() -> list[object]:
    import ray

    return [n for n in ray.nodes() if n.get("Alive")]
