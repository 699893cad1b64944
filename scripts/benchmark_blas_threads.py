"""What one BLAS thread costs: the numpy-heavy work of a stage, timed with bco's one thread and
with one thread per core, side by side in one run (alternating, best of --repeats).

bco limits BLAS to one thread on import (see bco/__init__.py) so that results do not depend on
the core count. This measures the price on the work where numpy's products are largest:
inferring a domain's demo actions (infer-demo-actions) and the exploration-coverage audit
(score-inference --exploration), on the pipeline's files (run `dvc repro` first). Only the
ratios are meant to be compared.

    python scripts/benchmark_blas_threads.py --domains reacher,ant
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

from threadpoolctl import threadpool_limits

from bco import io, layout
from bco.analysis.coverage import exploration_coverage
from bco.io import config
from bco.stages.infer import infer_demo_actions


def best_seconds(work: Callable[[], object], threads: list[int], repeats: int) -> list[float]:
    """The best time of `work` with each thread count, the counts alternating."""
    times: list[list[float]] = [[] for _ in threads]
    for _ in range(repeats):
        for i, n in enumerate(threads):
            with threadpool_limits(limits=n, user_api="blas"):
                started = time.perf_counter()
                work()
                times[i].append(time.perf_counter() - started)
    return [min(t) for t in times]


def measure(domain: str, cores: int, repeats: int) -> None:
    """Print the domain's rows: each work's best time with 1 and `cores` threads."""
    folder = layout.DATA / domain
    used = config.settings_for(layout.PARAMS, domain).demos.used
    transitions = io.read_transitions(folder / layout.EXPLORATION)
    demos = io.read_demos(folder / layout.DEMOS, used)
    model = io.read_model(folder / layout.INVERSE_MODEL)
    inferred = infer_demo_actions(demos, model, model_sha256="")
    works = {
        "infer": lambda: infer_demo_actions(demos, model, model_sha256=""),
        "coverage": lambda: exploration_coverage(
            model, transitions, inferred.obs, inferred.next_obs
        ),
    }
    for name, work in works.items():
        one, many = best_seconds(work, [1, cores], repeats)
        print(f"{domain:<12}{name:<12}{one:>14.3f}{many:>16.3f}{one / many:>8.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", default="reacher,ant")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    print(f"{'domain':<12}{'work':<12}{'1 thread (s)':>14}{f'{cores} threads (s)':>16}{'ratio':>8}")
    for domain in args.domains.split(","):
        measure(domain, cores, args.repeats)


if __name__ == "__main__":
    main()
