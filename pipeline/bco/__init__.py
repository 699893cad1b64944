"""bco: Behavioral Cloning from Observation as a pipeline of stage commands.

Importing bco limits BLAS (numpy's matrix products) to one thread in this process: BLAS splits a
product across its threads in ways that change the last bits of the result, so with the default
(one thread per core) a model would label and act differently on machines with other core
counts, and in a sweep's one-CPU Ray workers than in `dvc repro`. Parallel work runs in worker
processes instead, and torch is kept to one thread too (bco.training).
"""

import numpy  # noqa: F401  (loads the BLAS library that the limit below applies to)
from threadpoolctl import threadpool_limits

threadpool_limits(limits=1, user_api="blas")

__version__ = "0.1.0"
