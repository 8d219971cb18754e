"""BLAS thread limit for the structural solvers.

The dense and sparse-direct kernels here (SuperLU triangular solves, ``eigh`` of a few hundred
rows, tall-skinny products) are small enough that multi-threaded OpenBLAS spends most of its time
waking and synchronising threads — on a shared 2-core machine a 250 x 250 ``eigh`` took 1.6 s
with 2 threads and 0.02 s with one. :func:`blas_threads` limits the BLAS pool for the duration of
a block (``$COACH_RIG_BLAS_THREADS``, default 1) via ``threadpoolctl`` when it is installed and
is a no-op otherwise.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator


@contextlib.contextmanager
def blas_threads(n: int | None = None) -> Iterator[None]:
    """Limit BLAS threads to ``n`` (default ``$COACH_RIG_BLAS_THREADS`` or 1) inside the block."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional dependency
        yield
        return
    limit = n if n is not None else int(os.environ.get("COACH_RIG_BLAS_THREADS", "1"))
    with threadpool_limits(limits=limit, user_api="blas"):
        yield
