"""Compiled arithmetic of a secant-corrected Newton step (:meth:`SecantPairs.step`).

What a step does besides its solves with the kept LU factors, in one call instead of a
dozen NumPy operations on arrays of at most 16 rows: the pairs' ``B = J₀⁻¹·W`` and
``Sᵀ·B`` grown by the rows just solved, the k × k solve for the pairs' coefficients (the
vehicle kernel's LU with partial pivoting, :func:`vehicle_fmu.newton_kernel.lu_factor`),
and the corrected step. Units are those of the
caller (forces [N]); the arrays are read, the returned ones new unless nothing grew.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vehicle_fmu.newton_kernel import lu_factor, lu_solve

__all__ = ["corrected_step"]


@njit(cache=True)
def _dot(u: np.ndarray, v: np.ndarray) -> float:
    total = 0.0
    for i in range(u.shape[0]):
        total += u[i] * v[i]
    return total


@njit(cache=True)
def corrected_step(x0, s, b_kept, sb_kept, fresh, n):
    """The multi-secant step and the grown pairs.

    Parameters
    ----------
    x0
        ``J₀⁻¹·r`` (width,).
    s
        The pairs' force differences, oldest first (k, width).
    b_kept, sb_kept
        ``J₀⁻¹·w`` of the first j pairs (j, width) and their ``Sᵀ·B`` (j, j).
    fresh
        ``J₀⁻¹·w`` of the other k − j pairs (k − j, width).
    n
        How many of the newest pairs enter (1 ≤ n ≤ k), or 0: none.

    Returns
    -------
    step, b, sb, corrected
        ``x₀ + (S − B)·c`` with ``(Sᵀ·B)·c = Sᵀ·x₀`` on the newest n pairs (or a copy of
        ``x₀`` when n is 0 or that matrix is singular, ``corrected`` False then); ``B``
        (k, width) and ``Sᵀ·B`` (k, k) of every pair (``b_kept`` and ``sb_kept``
        themselves when ``fresh`` has no rows).
    """
    k, width = s.shape
    j = b_kept.shape[0]
    if j == k:
        b, sb = b_kept, sb_kept
    else:
        b = np.empty((k, width))
        b[:j] = b_kept
        b[j:] = fresh
        sb = np.empty((k, k))
        sb[:j, :j] = sb_kept
        for r in range(k):
            for c in range(j, k):
                sb[r, c] = _dot(s[r], b[c])
        for r in range(j, k):
            for c in range(j):
                sb[r, c] = _dot(s[r], b[c])
    step = x0.copy()
    if n <= 0:
        return step, b, sb, False
    lo = k - n
    a = sb[lo:, lo:].copy()
    rhs = np.empty(n)
    for r in range(n):
        rhs[r] = _dot(s[lo + r], x0)
    pivots = np.empty(n, dtype=np.int64)
    try:
        lu_factor(a, pivots)
    except Exception:  # singular: a zero pivot
        return step, b, sb, False
    coef = lu_solve(a, pivots, rhs)
    if not np.isfinite(_dot(coef, coef)):
        return step, b, sb, False
    for r in range(n):
        for i in range(width):
            step[i] += coef[r] * (s[lo + r, i] - b[lo + r, i])
    return step, b, sb, True
