"""Compiled steps of an IQN-ILS update (:mod:`cosim.master.iqn`).

An update is a few dozen vector operations on the coupling vector (about a thousand
entries in a train–bridge run) and a least-squares solve with a dozen columns. As NumPy and
LAPACK calls each is cheap, but together they cost a hundred microseconds a coupling
iteration inside a run; here they are two compiled calls:

- :func:`column_pair`: the scaled residual, the new column pair (Δr, ΔH(x)) written into
  the column store, the copy of H(x) kept for the next pair, and the new column's squared
  norm and non-zero count;
- :func:`least_squares_iterate`: the QR of the model's columns updated (the newest column
  inserted in front by classical Gram–Schmidt, reorthogonalised once, and Givens rotations;
  the oldest ones cut off at the end), the QR filter's test, the coefficients
  ``c = argmin ‖V·c + r‖`` by back substitution, and the next iterate ``H(x) + W·c``.

Layout: the QR factorisation ``V = Q·R`` of the k model columns (newest first) is kept as
``Qt`` (rows j < k: column j of Q, unit vectors orthogonal to each other) and ``R`` (upper
triangular in its leading k × k block, zero below the diagonal). The column store holds
one column per row, oldest first (:class:`cosim.master.iqn.ColumnStore`), so the model's
column i is row ``stop − 1 − i`` of the store's arrays.

The factorisation differs from a Householder QR of the same columns at round-off (both are
backward stable); ``tests/unit/test_master_iqn_kernel.py`` checks it against NumPy's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["DEPENDENT", "FILTERED", "SOLVED", "SUPPORT", "column_pair",
           "least_squares_iterate"]

SOLVED, SUPPORT, DEPENDENT, FILTERED = 0, 1, 2, 3
"""Outcomes of :func:`least_squares_iterate`: the iterate formed; or, the factorisation to
be formed from scratch instead (the caller's
:func:`~cosim.master.iqn.filtered_least_squares`): more columns than the support of any one
of them, a new column in the span of the others to round-off, a column the QR filter drops
(among them any with a zero diagonal entry of R, so the back substitution divides by none)."""

_DEPENDENT_RATIO = 1e-14
"""A new column whose part orthogonal to the kept ones is below this fraction of its norm
is taken as dependent on them."""


@njit(cache=True)
def column_pair(x, x_tilde, scale, r, r_last, x_tilde_last, v_out, w_out, new_pair):
    """The scaled residual ``r = (H(x) − x) / scale`` and, with ``new_pair``, the column
    pair ``v_out = r − r_last``, ``w_out = H(x) − x_tilde_last``; then ``x_tilde_last``
    becomes a copy of ``H(x)``. All arrays (n,); ``r`` must not be ``r_last``.

    Returns ``(v·v, non-zero entries of v)`` of the new column (zeros without one).
    """
    n = x.shape[0]
    for j in range(n):
        r[j] = (x_tilde[j] - x[j]) / scale[j]
    squared, nonzeros = 0.0, 0
    if new_pair:
        for j in range(n):
            v = r[j] - r_last[j]
            v_out[j] = v
            w_out[j] = x_tilde[j] - x_tilde_last[j]
            if v != 0.0:
                nonzeros += 1
        squared = np.dot(v_out, v_out)
    for j in range(n):
        x_tilde_last[j] = x_tilde[j]
    return squared, nonzeros


@njit(cache=True)
def _insert_front(Qt, R, k, v):
    """The factorisation of the k columns in ``Qt``, ``R`` made that of ``v`` followed by
    them (k + 1 columns); False (the factorisation unchanged) when ``v`` lies in their span
    to round-off."""
    n = v.shape[0]
    u = v.copy()
    w = np.zeros(k + 1)
    if k:
        Q = Qt[:k]
        for _ in range(2):  # Gram–Schmidt, reorthogonalised once
            p = np.dot(Q, u)
            back = np.dot(p, Q)
            for j in range(n):
                u[j] -= back[j]
            for i in range(k):
                w[i] += p[i]
    rho = math.sqrt(np.dot(u, u))
    if not rho > _DEPENDENT_RATIO * math.sqrt(np.dot(v, v)):
        return False
    row = Qt[k]
    for j in range(n):
        row[j] = u[j] / rho
    w[k] = rho
    # [v, V] = [Q, q]·M with M's first column (w, ρ) and R below it shifted right by one
    for i in range(k + 1):
        for j in range(k, 0, -1):
            R[i, j] = R[i, j - 1] if i < k else 0.0
        R[i, 0] = w[i]
    # Givens rotations of rows (i − 1, i), from the bottom, zero M's first column below
    # its first entry; the same rotations of Q's columns keep Q·M
    for i in range(k, 0, -1):
        a, b = R[i - 1, 0], R[i, 0]
        if b == 0.0:
            continue
        h = math.hypot(a, b)
        c, s = a / h, b / h
        for j in range(k + 1):
            x0, x1 = R[i - 1, j], R[i, j]
            R[i - 1, j] = c * x0 + s * x1
            R[i, j] = c * x1 - s * x0
        R[i, 0] = 0.0
        q0, q1 = Qt[i - 1], Qt[i]
        for j in range(n):
            y0, y1 = q0[j], q1[j]
            q0[j] = c * y0 + s * y1
            q1[j] = c * y1 - s * y0
    return True


@njit(cache=True)
def least_squares_iterate(Qt, R, keep, insert, V, W, norms, nonzeros, row_lo, row_hi, r,
                          x_tilde, eps):
    """The next IQN-ILS iterate from the kept factorisation of ``keep`` columns.

    Parameters
    ----------
    Qt, R
        The factorisation (module docstring) of the model's columns of the last update, at
        least ``keep`` of them; updated in place.
    keep, insert
        The first ``keep`` of them (the newest: the older ones are cut off) are the model's
        columns after the newest, which ``insert`` (bool) adds in front: the column store's
        row ``row_hi − 1``.
    V, W, norms, nonzeros
        The column store's arrays (one column per row, oldest first), its columns' norms
        and non-zero counts; the model's columns are its rows ``row_lo .. row_hi − 1``.
    r, x_tilde
        The scaled residual and H(x) of this iteration (n,).
    eps
        The QR filter's threshold: a column whose ``|R_ii|`` is below ``eps`` times its
        norm fails it.

    Returns
    -------
    status : int
        :data:`SOLVED`, or why the factorisation must be formed from scratch (``Qt`` and
        ``R`` then hold no valid factorisation).
    iterate : ndarray (n,)
        ``H(x) + W·c`` with ``c = argmin ‖V·c + r‖`` (empty unless solved).
    """
    k = row_hi - row_lo
    support = 0
    for p in range(row_lo, row_hi):
        support = max(support, nonzeros[p])
    if k > support:
        return SUPPORT, np.empty(0)
    if insert:
        if not _insert_front(Qt, R, keep, V[row_hi - 1]):
            return DEPENDENT, np.empty(0)
    for i in range(k):
        if abs(R[i, i]) < eps * max(norms[row_hi - 1 - i], 1e-300):
            return FILTERED, np.empty(0)
    y = np.dot(Qt[:k], r)
    c = np.empty(k)
    for i in range(k - 1, -1, -1):
        total = -y[i]
        for j in range(i + 1, k):
            total -= R[i, j] * c[j]
        c[i] = total / R[i, i]
    iterate = x_tilde.copy()
    n = iterate.shape[0]
    for i in range(k):
        column, ci = W[row_hi - 1 - i], c[i]
        for j in range(n):
            iterate[j] += ci * column[j]
    return SOLVED, iterate
