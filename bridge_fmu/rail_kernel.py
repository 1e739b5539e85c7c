"""Compiled products of a rail operator with nodal vectors (the per-iteration part of a
coupled bridge step): the rail motion at the contact points and the nodal load of the rail
forces; and the products of a few sparse rows (the deck-midpoint monitor) with two vectors.

Each follows the order of summation of SciPy's sparse product it replaces (``csr_matvecs``
for ``stacked @ [q, q̇, q̈]`` and ``rows @ [x, y]``, ``csc_matvec`` for ``n0.T @ f``): every
entry is a sum started at 0.0 of its terms in the stored order of the entries (of its row;
for the load, of the rows of N), so the results are those of the sparse products, bit for bit
(``tests/unit/test_bridge_speed_rail.py``). What they save is the work on unused products
(N'·q̈, N''·q̇, N''·q̈, the x_T rows but for N·q̇) and the per-call overhead of SciPy and
NumPy on arrays of a few hundred entries.

Units: q [m, rad], q̇ [m/s, rad/s], q̈ [m/s², rad/s²], ṡ [m/s], forces [N].
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["rail_load", "rail_motion", "row_pair_products"]


@njit(cache=True)
def _row_products(indptr, indices, data, row, q, qdot, qddot):
    """(A·q, A·q̇, A·q̈) of one CSR row, each summed from 0.0 in stored order."""
    pq = 0.0
    pv = 0.0
    pa = 0.0
    for jj in range(indptr[row], indptr[row + 1]):
        j = np.uint64(indices[jj])  # unsigned: no wraparound test of a negative index
        w = data[jj]
        pq += w * q[j]
        pv += w * qdot[j]
        pa += w * qddot[j]
    return pq, pv, pa


@njit(cache=True)
def rail_motion(indptr, indices, data, q, qdot, qddot, speed):
    """Rail-head motion at n contact points following each point.

    Parameters
    ----------
    indptr, indices, data
        CSR arrays of the stacked operator [N; ∂N/∂s; ∂²N/∂s²] (9n rows, row 3i + c of
        each block: component c ∈ (x_T, y_T, z_T) of point i).
    q, qdot, qddot
        Nodal dofs and their rates on the independent dofs (n_dofs,).
    speed
        ṡ of each point [m/s] (n,).

    Returns
    -------
    u, v, a : ndarray, shape (n, 2)
        (y_T, z_T) components of u = N·q, v = N·q̇ + ṡ·N'·q and
        a = N·q̈ + 2ṡ·N'·q̇ + ṡ²·N''·q, combined in that order.
    vx : ndarray, shape (n,)
        x_T component of N·q̇: the velocity of the rail's material at the point along the
        track (no convective term).
    yaw : ndarray, shape (n,)
        y_T component of N'·q: the rail's yaw ∂u_y/∂s [rad].
    """
    n = speed.shape[0]
    rows = 3 * n
    u = np.empty((n, 2))
    v = np.empty((n, 2))
    a = np.empty((n, 2))
    vx = np.empty(n)
    yaw = np.empty(n)
    for p in range(n):
        s_dot = speed[p]
        _, vx[p], _ = _row_products(indptr, indices, data, 3 * p, q, qdot, qddot)
        for c in range(2):
            r = 3 * p + 1 + c
            n_q, n_qd, n_qdd = _row_products(indptr, indices, data, r, q, qdot, qddot)
            d1_q, d1_qd, _ = _row_products(indptr, indices, data, rows + r, q, qdot, qddot)
            d2_q, _, _ = _row_products(indptr, indices, data, 2 * rows + r, q, qdot, qddot)
            u[p, c] = n_q
            v[p, c] = n_qd + s_dot * d1_q
            a[p, c] = n_qdd + 2.0 * s_dot * d1_qd + (s_dot * s_dot) * d2_q
            if c == 0:
                yaw[p] = d1_q
    return u, v, a, vx, yaw


@njit(cache=True)
def rail_load(indptr, indices, data, forces, n_dofs):
    """Nodal load Nᵀ·f of rail forces.

    Parameters
    ----------
    indptr, indices, data
        CSR arrays of N (3n rows; further rows of a stacked operator are not read).
    forces
        Rail forces, components (x_T, y_T, z_T) of each point [N], flat (3n,).
    n_dofs
        Number of independent dofs.

    Returns
    -------
    ndarray, shape (n_dofs,)
        Generalised forces [N, N·m], accumulated row by row of N in stored order (the order
        of SciPy's ``csc_matvec`` on Nᵀ).
    """
    out = np.zeros(n_dofs)
    for r in range(forces.shape[0]):
        f = forces[r]
        for jj in range(indptr[r], indptr[r + 1]):
            out[np.uint64(indices[jj])] += data[jj] * f
    return out


@njit(cache=True)
def row_pair_products(indptr, indices, data, x, y):
    """Products of the rows of a CSR matrix with two vectors.

    Parameters
    ----------
    indptr, indices, data
        CSR arrays of a matrix (r, n).
    x, y
        Vectors (n,).

    Returns
    -------
    ndarray, shape (r, 2)
        Columns A·x and A·y, the sums of ``A @ column_stack([x, y])``.
    """
    rows = indptr.shape[0] - 1
    out = np.empty((rows, 2))
    for r in range(rows):
        px = 0.0
        py = 0.0
        for jj in range(indptr[r], indptr[r + 1]):
            j = np.uint64(indices[jj])  # unsigned: no wraparound test of a negative index
            w = data[jj]
            px += w * x[j]
            py += w * y[j]
        out[r, 0] = px
        out[r, 1] = py
    return out
