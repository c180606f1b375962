"""BLAS threading: one thread where extra threads only change the rounding.

On the small dense matrices of a modal problem (a few dozen rows) BLAS threads do not
speed anything up, and where an answer is the end of a long chain of flat decisions (the
allocated bounds' SLSQP search) their different summation order moves the result.  The
threads are limited through :mod:`threadpoolctl`, which knows every BLAS a process has
loaded (OpenBLAS, MKL, BLIS, ...), and restored on leaving the block.
"""

from __future__ import annotations

from contextlib import contextmanager, nullcontext

from threadpoolctl import threadpool_info, threadpool_limits


def blas_threads() -> list[int]:
    """Thread counts of the BLAS libraries loaded in this process."""
    return [int(p["num_threads"]) for p in threadpool_info() if p.get("user_api") == "blas"]


@contextmanager
def single_thread_blas():
    """Every loaded BLAS limited to one thread inside the block, the previous counts
    restored after; yields whether any BLAS was found (False: none loaded, nothing to
    limit)."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield bool(blas_threads())


def blas_limited(threads: int | None):
    """A context in which every loaded BLAS uses at most ``threads`` threads (the previous
    counts restored after); ``None``: the BLAS as it is, nothing changed."""
    if threads is None:
        return nullcontext()
    return threadpool_limits(limits=int(threads), user_api="blas")
