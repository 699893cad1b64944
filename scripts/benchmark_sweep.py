"""Sweep throughput on simulated Ray clusters: the same cells on one node, then on two.

    unshare -n sh -c 'ip link set lo up; exec python scripts/benchmark_sweep.py'

Each configuration is a fresh `ray.cluster_utils.Cluster` (nodes of --cpus-per-node CPUs each)
running the same cells (the committed grid restricted by --domains, --methods, --seeds) from
scratch, nothing stored. Prints cells/hour per configuration and the two-node/one-node ratio,
measured back to back in one run. On a 2-core machine two 1-CPU nodes share the machine with
the driver: the ratio shows what scheduling over nodes costs, not a second machine's gain.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import ray
from ray.cluster_utils import Cluster

from bco import io
from bco.io import config
from bco.io import sweeps as sweep_io
from bco.sweeps import driver, grid
from bco.sweeps.cells import DomainInputs

REPO = Path(__file__).resolve().parents[1]


def _plans(args: argparse.Namespace) -> tuple[list[grid.CellPlan], dict]:
    params = config.check_params(REPO / "params.yaml")
    study = config.check_study(REPO / "paper" / "params.yaml", params)
    domains = args.domains.split(",")
    inputs, digests = {}, {}
    for d in domains:
        demos, actions, reference, hashes = sweep_io.read_domain_inputs(REPO / "data", d)
        inputs[d], digests[d] = DomainInputs(demos, actions, reference), grid.digest(hashes)
    plans = grid.expand(
        params, study, inputs=digests, code="benchmark", domains=domains,
        methods=args.methods.split(","), seeds=args.seeds,
    )  # fmt: skip
    return plans, inputs


def _run(nodes: int, cpus: int, plans: list[grid.CellPlan], inputs: dict, scratch: Path) -> float:
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": cpus})
    for _ in range(nodes - 1):
        cluster.add_node(num_cpus=cpus)
    cluster.wait_for_nodes()
    driver.connect(cluster.address)
    try:
        started = time.perf_counter()
        outcome = driver.run_sweep(
            plans, inputs, save=lambda *_: None, scratch=scratch, model_hash=io.model_sha256
        )
        seconds = time.perf_counter() - started
        assert not outcome.failures, outcome.failures[0].message
        used = len({row["node"] for row in outcome.rows})
    finally:
        ray.shutdown()
        cluster.shutdown()
    rate = len(plans) / seconds * 3600
    print(f"{nodes} node(s) x {cpus} CPU: {len(plans)} cells in {seconds:.1f} s = "
          f"{rate:.0f} cells/hour ({used} nodes ran cells)")  # fmt: skip
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--domains", default="mountaincar")
    parser.add_argument("--methods", default="bco0,bc")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--cpus-per-node", type=int, default=1)
    parser.add_argument("--scratch", type=Path, default=Path("/tmp/bco-sweep-benchmark"))
    args = parser.parse_args()
    plans, inputs = _plans(args)
    one = _run(1, args.cpus_per_node, plans, inputs, args.scratch)
    two = _run(2, args.cpus_per_node, plans, inputs, args.scratch)
    print(f"two nodes / one node: {two / one:.2f}x")


if __name__ == "__main__":
    main()
