"""Fixed thread counts where bco computes, so results do not depend on the machine.

BLAS (numpy's matrix products) and torch split a product across their threads in ways that
change the last bits of the result: with their defaults (one thread per core) a model would
label and act differently on machines with other core counts, and in a sweep's one-CPU Ray
workers than in `dvc repro`. So bco computes on fixed counts: one BLAS thread, and
`BCO_TORCH_THREADS` torch threads (1 unless set). Parallel work runs in worker processes instead.

Importing bco changes nothing: the limits are applied by the `bco` command for its run
(`fixed_threads`), by the worker processes bco starts (`limit_worker_threads`), and by a library
user who wants the command's bytes from the core functions (`with fixed_threads(): ...`).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

TORCH_THREADS_VARIABLE = "BCO_TORCH_THREADS"
_OMP = "OMP_NUM_THREADS"  # what torch sizes its thread pool by when it is first imported


def torch_threads() -> int:
    """The torch thread count bco computes with: `BCO_TORCH_THREADS`, or 1."""
    return int(os.environ.get(TORCH_THREADS_VARIABLE, "1"))


@contextmanager
def fixed_threads() -> Iterator[None]:
    """One BLAS thread and `torch_threads()` torch threads inside; the caller's limits after.

    torch is not imported for it: commands that only act never load torch, and its import
    costs seconds. Where torch is not loaded yet, OMP_NUM_THREADS is set inside instead, which
    torch reads when a training core imports it (after the block such a torch keeps that count).
    """
    import numpy  # noqa: F401  (loads the BLAS library that the limit applies to)
    from threadpoolctl import threadpool_limits

    torch = sys.modules.get("torch")
    before = None if torch is None else torch.get_num_threads()
    if torch is not None:
        torch.set_num_threads(torch_threads())
    saved = os.environ.get(_OMP)
    os.environ[_OMP] = str(torch_threads())
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            yield
    finally:
        if saved is None:
            os.environ.pop(_OMP, None)
        else:
            os.environ[_OMP] = saved
        if torch is not None:
            torch.set_num_threads(before)


def limit_worker_threads() -> None:
    """The same limits for the rest of a rollout worker process that bco starts; torch's only
    where the worker has it already (a rollout worker that never trains need not load it)."""
    import numpy  # noqa: F401
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(torch_threads())
