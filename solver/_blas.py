"""Deterministic linear algebra: every solver entry point runs its BLAS/LAPACK calls on one thread.

OpenBLAS splits a matrix product over its threads and adds the partial sums in an order that depends on
the thread count, so the same request gave results differing by ~1e-8 (relative) between a process with
``OPENBLAS_NUM_THREADS=1`` (a worker, the CLI in a test) and one with the default (a notebook).  Pinning
the BLAS pools to one thread for the duration of a solve makes a result a function of the request alone;
the matrices here are small (hundreds to a few thousand rows), so threads gained little anyway.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import TypeVar

from threadpoolctl import threadpool_limits

F = TypeVar("F", bound=Callable)

_local = threading.local()


def single_threaded_blas(fn: F) -> F:
    """Decorate a solver entry point so that BLAS/LAPACK (NumPy's, SciPy's and Numba's) use one thread.

    Nested entry points (``simulate`` calling ``modal_analysis``) enter the limit once: re-reading the
    loaded libraries costs about a millisecond.
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if getattr(_local, "depth", 0):
            return fn(*args, **kwargs)
        _local.depth = 1
        try:
            with threadpool_limits(limits=1, user_api="blas"):
                return fn(*args, **kwargs)
        finally:
            _local.depth = 0

    return wrapper  # type: ignore[return-value]
