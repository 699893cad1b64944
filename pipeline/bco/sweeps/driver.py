"""Running a sweep's cells as Ray tasks, on this machine or on a Ray cluster.

Ray schedules, retries and moves data; this module only submits the cells, hands each finished
row to `save` as it arrives (so an interrupted sweep keeps what it finished) and reports
progress. BCO(0) and BCO(alpha) cells of one domain and seed share one pre-demonstration task
(exploration and the inverse model), passed to them as a Ray object: it is computed once, and
Ray recomputes it from its lineage if the node holding it is lost.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from bco.stages.bco0 import PreDemo
from bco.sweeps.cells import DomainInputs, ModelHash, pre_demo, run_cell
from bco.sweeps.grid import CellPlan
from bco.threads import fixed_threads


class Scratch(Protocol):
    """Where a running cell records its attempts on its node (bco.io.sweeps.Scratch)."""

    def start(self, key: str) -> int: ...

    def finish(self, key: str) -> None: ...


@dataclass(frozen=True)
class Progress:
    """Where a sweep stands: cells to run, finished, failed, and how many are running now."""

    total: int
    done: int
    failed: int
    running: int


@dataclass
class Failure:
    plan: CellPlan
    message: str


@dataclass
class Outcome:
    rows: list[dict[str, Any]] = field(default_factory=list)
    failures: list[Failure] = field(default_factory=list)


def connect(address: str | None = None, num_cpus: int | None = None) -> dict[str, float]:
    """ray.init on this machine (address None) or on the cluster at `address`; its resources."""
    import ray

    from bco.errors import BcoError

    if address:
        check_address(address)
    if not ray.is_initialized():
        # "local" starts a fresh instance even where RAY_ADDRESS names another. The dashboard is
        # a web server nobody here reads; workers' output would interleave with the progress bar.
        try:
            ray.init(
                address=address or "local",
                num_cpus=None if address else num_cpus,
                include_dashboard=False,
                log_to_driver=False,
            )
        except (ConnectionError, ValueError, RuntimeError) as exc:
            where = f"--address {address}" if address else "local Ray"
            raise BcoError(f"{where}: Ray did not start ({' '.join(str(exc).split())})") from None
    return dict(ray.cluster_resources())


def check_address(address: str) -> None:
    """Refuse an address where nothing listens, in seconds: Ray itself keeps retrying for
    minutes before it gives up."""
    import socket

    from bco.errors import BcoError

    if address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise BcoError(f"--address {address}: expected HOST:PORT, ray://HOST:PORT or auto")
    if not 0 < int(port) < 65536:
        raise BcoError(f"--address {address}: port {port} is outside 1..65535")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise BcoError(f"--address {address}: no Ray cluster answers there ({exc})") from None


def _pre_demo_task(settings: dict[str, Any], inputs: DomainInputs) -> PreDemo:
    with fixed_threads():  # one CPU per task, as Ray schedules them
        return pre_demo(settings, inputs)


def _cell_task(
    plan: CellPlan,
    inputs: DomainInputs,
    pre: PreDemo | None,
    scratch: Scratch,
    model_hash: ModelHash,
) -> dict[str, Any]:
    import ray

    attempt = scratch.start(plan.key)
    with fixed_threads():
        row = run_cell(plan, inputs, pre, model_hash)
    row.update(attempts=attempt, node=ray.get_runtime_context().get_node_id())
    scratch.finish(plan.key)
    return row


def run_sweep(
    plans: list[CellPlan],
    inputs: dict[str, DomainInputs],
    *,
    save: Callable[[CellPlan, dict[str, Any]], None],
    scratch: Scratch,
    model_hash: ModelHash,
    retries: int = 3,
    progress: Callable[[Progress], None] | None = None,
) -> Outcome:
    """Run every cell of `plans` on the connected Ray cluster (see `connect`).

    `scratch` records each cell's attempts on its node (`bco.io.sweeps.Scratch`, passed in: the
    driver touches no file itself); `model_hash` names in-memory models in BCO(alpha)'s
    iteration rows (`bco.io.model_sha256`).
    A worker that dies mid-cell has its task rerun by Ray, up to `retries` times; a cell that
    raises (a bad setting) is not retried, and is reported in the outcome, not raised.
    """
    import ray

    options: dict[str, Any] = {"num_cpus": 1, "max_retries": retries, "retry_exceptions": False}
    # SPREAD: independent CPU-bound tasks over every node, not packed where their inputs are.
    options["scheduling_strategy"] = "SPREAD"
    cell_task = ray.remote(**options)(_cell_task)
    pre_task = ray.remote(**options)(_pre_demo_task)
    shared = {d: ray.put(inputs[d]) for d in sorted({p.cell.domain for p in plans})}
    pre_refs: dict[str, Any] = {}
    pending: dict[Any, CellPlan] = {}
    for plan in plans:
        pre = None
        if plan.pre_demo_key is not None:
            if plan.pre_demo_key not in pre_refs:
                pre_refs[plan.pre_demo_key] = pre_task.remote(
                    plan.settings, shared[plan.cell.domain]
                )
            pre = pre_refs[plan.pre_demo_key]
        ref = cell_task.remote(plan, shared[plan.cell.domain], pre, scratch, model_hash)
        pending[ref] = plan
    outcome = Outcome()
    cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
        for ref in ready:
            plan = pending.pop(ref)
            try:
                row = ray.get(ref)
            except ray.exceptions.RayError as exc:
                outcome.failures.append(Failure(plan, failure_line(exc)))
            else:
                save(plan, row)
                outcome.rows.append(row)
        if progress is not None:
            done, failed = len(outcome.rows), len(outcome.failures)
            progress(Progress(len(plans), done, failed, min(len(pending), cpus)))
    return outcome


def failure_line(exc: Exception) -> str:
    """One line for a failed cell: the cell's own exception where Ray kept it."""
    cause = getattr(exc, "cause", None)
    if isinstance(cause, Exception):
        exc = cause
    text = " ".join(str(exc).split())
    first = text.split(" Traceback ")[0]
    return f"{type(exc).__name__}: {first[:300]}"
