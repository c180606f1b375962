"""Products of a tall matrix with a small one, in row blocks.

The LP's condensed columns, the ZOH trajectories and the switching functions are all
``X @ Y`` with ``X`` tall (``K m`` or ``K`` rows) and ``Y`` at most ``n x n``.  One such
product is a skinny GEMM that a threaded BLAS splits across cores; on a shared machine
with busy cores the threads wait for each other (measured here on 2 cores under load:
``120000 x 12 @ 12 x 12`` median 64 ms as one call, 2 ms in blocks of 1024 rows, which
stay below OpenBLAS' threading threshold and in cache).
"""

from __future__ import annotations

import numpy as np

__all__ = ["BLOCK_ROWS", "matmul_rows"]

#: rows per block (12 x 1024 doubles = 96 kB)
BLOCK_ROWS = 1024


def matmul_rows(X: np.ndarray, Y: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``X @ Y`` computed :data:`BLOCK_ROWS` rows of ``X`` at a time.

    Parameters
    ----------
    X : ndarray, shape (R, p)
    Y : ndarray, shape (p, q) or (p,)
    out : ndarray, shape (R, q) or (R,), optional
        Written in place (must not overlap ``X``) and returned.

    Returns
    -------
    ndarray, shape (R, q) or (R,)
    """
    if out is None:
        out = np.empty((X.shape[0],) + Y.shape[1:], dtype=np.result_type(X, Y))
    for a in range(0, X.shape[0], BLOCK_ROWS):
        np.matmul(X[a:a + BLOCK_ROWS], Y, out=out[a:a + BLOCK_ROWS])
    return out
