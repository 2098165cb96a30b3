"""Celery worker of the CVFST service.

BLAS is pinned to one thread per process *before* anything imports NumPy: a worker host runs one
process per core, and threaded BLAS inside each would oversubscribe the cores.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
