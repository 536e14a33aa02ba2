"""One BLAS thread for the many small matrix products of identification.

The regressors here are a few hundred rows by a few dozen columns: a multi-threaded BLAS spends
more on waking its threads than on the product (a 700 x 69 SVD took 36 ms with OpenBLAS's
threads on a busy two-core machine, 1.2 ms on one). ``threadpoolctl`` (in the ``identify``
extra) limits them while the search runs; without it the code runs as it is, only slower.
"""

from __future__ import annotations

import contextlib


def single_thread() -> contextlib.AbstractContextManager:
    """A context in which numpy's BLAS uses one thread (a no-op without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - the extra is missing: correct, only slower
        return contextlib.nullcontext()
    return threadpool_limits(1)
