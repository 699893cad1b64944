"""The bounds of every numeric setting, shared by the command-line options and the params.yaml
schema, so a value refused on one is refused on the other."""

from __future__ import annotations

SEED_MAX = 2**31 - 1
"""Seeds stay below 2**31, so seed + episode index fits every integer type a seed passes through
(gymnasium, numpy, parquet's int64)."""
MANY = 10**6
"""Episodes, epochs, iterations: more than any run needs, far from overflow."""
STEPS_MAX = 10**8
"""Environment steps of one run; beyond it the transitions would not fit in memory."""
BIG = 10**10
"""Interaction budgets (generator steps, post-demo interactions)."""
BATCH_MAX = 10**7
WORKERS_MAX = 1024
LR_MAX = 10.0
ALPHA_MAX = 100.0
HIDDEN_MAX = 16_384
"""Units of one hidden layer: a 16k x 16k layer is already 1 GiB of float32 weights."""
