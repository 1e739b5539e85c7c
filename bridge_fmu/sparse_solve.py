"""Solves with the sparse LU factors of SuperLU by compiled triangular solves.

``scipy.sparse.linalg.SuperLU.solve`` costs 50–80 µs for one right-hand side of the paper
bridge's effective stiffness (834 dofs, 12 000 non-zeros in L and U), most of it outside the
arithmetic; the two triangular solves over the same factors, compiled, take a fraction of
that. :class:`FactorSolve` keeps SuperLU's factors and permutations and solves with them:
with ``Pr·A·Pc = L·U`` (SuperLU's ``perm_r``, ``perm_c``), ``A·x = b`` is ``L·U·y = Pr·b``,
``x = Pc·y``. The result equals SuperLU's to round-off (the same factors, another summation
order inside the supernodes; ``tests/unit/test_bridge_speed_solve.py``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla
from numba import njit
from numpy.typing import NDArray

__all__ = ["FactorSolve", "compressed_arrays", "triangular_solve"]


class FactorSolve:
    """One-right-hand-side solves with the factors of ``lu`` (a ``SuperLU`` object).

    Parameters
    ----------
    lu
        Factors of a square matrix A (n, n).
    """

    def __init__(self, lu: spla.SuperLU) -> None:
        lower, upper = lu.L.tocsc(), lu.U.tocsc()
        n = lu.shape[0]
        self.n = n
        self._lower = compressed_arrays(lower)
        self._upper = compressed_arrays(upper)
        self._lower_diag = np.ascontiguousarray(lower.diagonal(), dtype=float)
        self._upper_diag = np.ascontiguousarray(upper.diagonal(), dtype=float)
        self._perm_r = np.ascontiguousarray(lu.perm_r, dtype=np.int64)
        self._perm_c = np.ascontiguousarray(lu.perm_c, dtype=np.int64)
        self.factors = (*self._lower, self._lower_diag, *self._upper, self._upper_diag,
                        self._perm_r, self._perm_c)
        """The arguments after ``b`` of :func:`triangular_solve`: L's and U's CSC arrays and
        diagonals, SuperLU's row and column permutations."""

    def solve(self, b: NDArray) -> NDArray:
        """x with A·x = b, for b of shape (n,) (a new array owning its data)."""
        b = np.ascontiguousarray(b, dtype=float)
        if b.shape != (self.n,):
            raise ValueError(f"right-hand side must have shape ({self.n},), got {b.shape}")
        x = np.empty(self.n)
        triangular_solve(b, *self.factors, x)
        return x


def compressed_arrays(matrix) -> tuple[NDArray, NDArray, NDArray]:
    """(indptr, indices, data) of a CSC or CSR matrix as it stores them (64-bit indices,
    float values; no entries summed or sorted), for compiled products and solves that sum in
    its stored order."""
    return (np.ascontiguousarray(matrix.indptr, dtype=np.int64),
            np.ascontiguousarray(matrix.indices, dtype=np.int64),
            np.ascontiguousarray(matrix.data, dtype=float))


@njit(cache=True)
def triangular_solve(b, l_ptr, l_idx, l_val, l_diag, u_ptr, u_idx, u_val, u_diag, perm_r,
                     perm_c, x):
    """x = Pc·U⁻¹·L⁻¹·Pr·b into ``x`` with L (lower) and U (upper) in CSC (indices in any
    order)."""
    n = b.shape[0]
    z = np.empty(n)
    for i in range(n):
        z[perm_r[i]] = b[i]
    # unsigned row indices: no wraparound test of a negative index in the inner loops
    for j in range(np.uint64(n)):  # L·w = Pr·b, column by column
        w = z[j] / l_diag[j]
        z[j] = w
        if w != 0.0:
            for p in range(np.uint64(l_ptr[j]), np.uint64(l_ptr[j + 1])):
                i = np.uint64(l_idx[p])
                if i > j:
                    z[i] -= l_val[p] * w
    for jr in range(np.uint64(n)):  # U·y = w, the last column first
        j = np.uint64(n - 1) - jr
        y = z[j] / u_diag[j]
        z[j] = y
        if y != 0.0:
            for p in range(np.uint64(u_ptr[j]), np.uint64(u_ptr[j + 1])):
                i = np.uint64(u_idx[p])
                if i < j:
                    z[i] -= u_val[p] * y
    for i in range(n):
        x[i] = z[perm_c[i]]
