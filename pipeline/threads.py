"""dde owns its BLAS thread count: one thread, whatever the caller's environment.

dde's dense matrices are tiny (the 15-state LQR designs, Kalman decompositions, KKT
solves of a few dozen unknowns): a multithreaded OpenBLAS spends more on waking its
threads than on the work (measured on 2 cores: a 15 × 15 triangular solve 0.7–6.5 ms
threaded against ~20 µs single-threaded). dde's parallelism is processes (sweeps and
``dde reproduce`` run one worker per core), each with one BLAS thread.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_blas() -> None:
    """This process and its children use one BLAS thread (the ``dde`` command)."""
    for var in BLAS_VARIABLES:
        os.environ[var] = "1"  # read when numpy loads OpenBLAS, inherited by workers
    if "numpy" in sys.modules:  # loaded already: set the running pools too
        from threadpoolctl import threadpool_limits

        threadpool_limits(1, user_api="blas")


@contextlib.contextmanager
def blas_threads(n: int = 1) -> Iterator[None]:
    """At most ``n`` BLAS threads inside the block (the Python API: the caller's own
    numpy work outside it keeps its settings)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(n, user_api="blas"):
        yield
