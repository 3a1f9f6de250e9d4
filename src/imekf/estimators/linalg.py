"""Small dense linear algebra for the compiled estimators (no allocation)."""

from __future__ import annotations

import math

from imekf.precompiled import njit


@njit(cache=True)
def cholesky_lower(A, n, L):
    """Cholesky factor of the leading n x n block of a symmetric matrix.

    Parameters
    ----------
    A : ndarray, shape (>= n, >= n)
        Symmetric matrix; its lower triangle is read.
    n : int
        Size of the block.
    L : ndarray, shape (>= n, >= n)
        Output: the lower-triangular factor, A = L L^T (entries above the
        diagonal are not written).

    Returns
    -------
    bool
        True when the block is positive definite (every pivot positive and finite).
    """
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not 0.0 < d < math.inf:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
    return True
