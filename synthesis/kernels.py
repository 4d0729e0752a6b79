"""Compiled (numba) kernels for value iteration.

``gauss_seidel_max`` runs in-place Gauss-Seidel value iteration for maximal
reachability on a CSR matrix whose rows are ordered ``x * A + a``:
``v[x] <- max_a (c[x*A + a] + sum_j M[x*A + a, j] v[j])``, sweeping the states in
the given order, until the largest change of a sweep (absolute, or relative to
the new value) is below ``tol``. Gauss-Seidel uses values updated earlier in the
same sweep, which typically halves the number of sweeps of Jacobi iteration; it
converges to the same fixed point from below.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def gauss_seidel_max(indptr, indices, data, c, v, order, A, tol, max_iter, relative):
    """Returns ``(sweeps, residual)``; updates ``v`` in place."""
    residual = np.inf
    it = 0
    while it < max_iter:
        it += 1
        residual = 0.0
        for k in range(order.shape[0]):
            x = order[k]
            best = -np.inf
            for a in range(A):
                r = x * A + a
                s = c[r]
                for j in range(indptr[r], indptr[r + 1]):
                    s += data[j] * v[indices[j]]
                if s > best:
                    best = s
            d = abs(best - v[x])
            if relative and best > 0.0:
                d /= best
            if d > residual:
                residual = d
            v[x] = best
        if residual < tol:
            break
    return it, residual
