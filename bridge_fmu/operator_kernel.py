"""Compiled assembly of the rail interpolation operators of a set of contact points (the
per-macro-step part of :class:`bridge_fmu.rail_operator.RailOperatorCache`).

The same formulas as :func:`bridge_fmu.deck_interpolation.section_point_matrix`,
:meth:`DeckInterpolation.point_matrix` and :meth:`DeckInterpolation.rail_matrices`, evaluated
point by point with numba instead of as some forty NumPy operations on (5m, 3, 12) arrays: for
each of the five arc-length stencil points of each contact point, the 3 × 12 matrix of the
rail-head displacement (track-frame components) per global element dof, the central
differences in s, and the product with the element's rows of T (independent dofs, their
non-zero entries); and the CSR structure of the operator. Agreement with the NumPy path is
to round-off (``tests/unit/test_bridge_operator_kernel.py``); leaving out T's zero entries
changes nothing (``tests/unit/test_bridge_speed_rail.py``: bit for bit).

Units: lengths [m], arc lengths [m]; matrices are dimensionless (per dof: m/m, m/rad).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vehicle_fmu.track import _bisect_right, _sigma, _track_points

__all__ = ["one_track_operator", "rail_operator_arrays", "rail_operator_data",
           "rail_operator_indices"]


@njit(cache=True)
def _section_point(x: float, length: float, r: np.ndarray, out: np.ndarray,
                   trans: np.ndarray, rot: np.ndarray) -> None:
    """``section_point_matrix`` of one point into ``out`` (3, 12), element frame
    (``trans``, ``rot``: scratch arrays (3, 12))."""
    L = length
    xi = x / L
    lin = (1.0 - xi, xi)
    herm = (1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3,
            L * (-(xi**2) + xi**3))
    dherm = ((-6 * xi + 6 * xi**2) / L, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / L,
             -2 * xi + 3 * xi**2)
    sign = (1.0, -1.0, 1.0, -1.0)
    bend_y = (1, 5, 7, 11)
    bend_z = (2, 4, 8, 10)
    trans[:] = 0.0
    rot[:] = 0.0
    trans[0, 0], trans[0, 6] = lin[0], lin[1]
    rot[0, 3], rot[0, 9] = lin[0], lin[1]
    for j in range(4):
        trans[1, bend_y[j]] = herm[j]
        trans[2, bend_z[j]] = herm[j] * sign[j]
        rot[1, bend_z[j]] = -dherm[j] * sign[j]
        rot[2, bend_y[j]] = dherm[j]
    rx, ry, rz = r[0], r[1], r[2]
    for c in range(12):  # θ × r = −r × θ
        out[0, c] = trans[0, c] + rot[1, c] * rz - rot[2, c] * ry
        out[1, c] = trans[1, c] + rot[2, c] * rx - rot[0, c] * rz
        out[2, c] = trans[2, c] + rot[0, c] * ry - rot[1, c] * rx


@njit(cache=True)
def _rail_point(e: int, sigma: float, position: np.ndarray, frame: np.ndarray,
                rotations: np.ndarray, lengths: np.ndarray, deck_sigma: np.ndarray,
                starts: np.ndarray, out: np.ndarray, scratch: np.ndarray) -> None:
    """Track-frame components of the displacement of one rail point per global dof of its
    deck element ``e``, into ``out`` (3, 12) (``rail_matrices`` for one point;
    ``scratch``: (5, 3, 12))."""
    R = rotations[e]
    L = lengths[e]
    x = L * (sigma - deck_sigma[e]) / (deck_sigma[e + 1] - deck_sigma[e])
    d0, d1, d2 = (position[0] - starts[e, 0], position[1] - starts[e, 1],
                  position[2] - starts[e, 2])
    r = scratch[4, 0, :3]
    for i in range(3):
        r[i] = R[0, i] * d0 + R[1, i] * d1 + R[2, i] * d2
    r[0] -= x
    local = scratch[0]
    _section_point(x, L, r, local, scratch[2], scratch[3])
    # global N = R·local_b·Rᵀ per 3 × 3 block b, then the track frame: Fᵀ·N
    left = scratch[1]
    for i in range(3):
        for c in range(12):
            left[i, c] = R[i, 0] * local[0, c] + R[i, 1] * local[1, c] + R[i, 2] * local[2, c]
    glob = scratch[2]
    for i in range(3):
        for b in range(4):
            for j in range(3):
                glob[i, 3 * b + j] = (left[i, 3 * b] * R[j, 0] + left[i, 3 * b + 1] * R[j, 1]
                                      + left[i, 3 * b + 2] * R[j, 2])
    for i in range(3):
        for c in range(12):
            out[i, c] = frame[0, i] * glob[0, c] + frame[1, i] * glob[1, c] \
                + frame[2, i] * glob[2, c]


@njit(cache=True)
def rail_operator_data(elem, sigma, position, frame, rotations, lengths, deck_sigma, starts,
                       t_ptr, t_rows, t_vals, ds):
    """CSR data of N, ∂N/∂s and ∂²N/∂s² on the independent dofs for m contact points.

    Parameters
    ----------
    elem
        Deck element of each contact point (m,).
    sigma, position, frame
        Deck arc length [m] (5m,), rail-point position in G [m] (5m, 3) and track frame
        (5m, 3, 3) at the five stencil arc lengths s, s + δ, s + 2δ, s − δ, s − 2δ (blocks of
        m, in that order).
    rotations, lengths, deck_sigma, starts
        Deck element frames (ne, 3, 3), lengths [m] (ne,), node arc lengths [m] (ne + 1,)
        and start-node positions [m] (ne, 3).
    t_ptr, t_rows, t_vals
        Rows of T on each element's w independent dofs, by columns without the zero
        entries: column j of element e has the entries ``t_vals[k]`` in the element dof
        rows ``t_rows[k]`` (ascending) for k in ``t_ptr[e, j] .. t_ptr[e, j + 1] − 1``;
        ``t_ptr`` is (ne, w + 1).
    ds
        Stencil step δ [m].

    Returns
    -------
    ndarray, shape (3, m, 3, w)
        Block d ∈ (N, ∂N/∂s, ∂²N/∂s²), row 3i + c of point i on the w independent dofs of
        its element (five-point central differences for the derivatives).

    Each entry is the sum over the element dofs, in ascending order, of the element matrix
    times T. Leaving out T's zero entries (most of T is the identity) leaves every sum as it
    is, bit for bit, for finite element matrices: a sum started at +0.0 is not changed by a
    term ±0.0.
    """
    m = elem.shape[0]
    w = t_ptr.shape[1] - 1
    out = np.empty((3, m, 3, w))
    stencil = np.empty((5, 3, 12))
    scratch = np.empty((5, 3, 12))
    v = np.empty((3, 3, 12))  # N, ∂N/∂s, ∂²N/∂s² of a point on its element's dofs
    for p in range(m):
        e = elem[p]
        for k in range(5):
            q = k * m + p
            _rail_point(e, sigma[q], position[q], frame[q], rotations, lengths, deck_sigma,
                        starts, stencil[k], scratch)
        for i in range(3):
            for c in range(12):
                b0 = stencil[0, i, c]
                bp, bpp, bm, bmm = stencil[1, i, c], stencil[2, i, c], stencil[3, i, c], \
                    stencil[4, i, c]
                v[0, i, c] = b0
                v[1, i, c] = (8 * (bp - bm) - (bpp - bmm)) / (12 * ds)
                v[2, i, c] = (16 * (bp + bm) - (bpp + bmm) - 30 * b0) / (12 * ds**2)
        for d in range(3):
            for i in range(3):
                for j in range(w):
                    acc = 0.0
                    for k in range(t_ptr[e, j], t_ptr[e, j + 1]):
                        acc += v[d, i, np.uint64(t_rows[k])] * t_vals[k]
                    out[d, p, i, j] = acc
    return out


@njit(cache=True)
def rail_operator_indices(elem, slots, n_slots, element_cols):
    """CSR structure (32-bit) of the stacked operator [N; ∂N/∂s; ∂²N/∂s²] whose data
    :func:`rail_operator_data` returns.

    Parameters
    ----------
    elem
        Deck element of each active contact point (m,).
    slots
        Slot index of each active point, ascending (m,).
    n_slots
        Number of contact slots n (inactive slots have empty rows).
    element_cols
        Independent dofs of each deck element (ne, w).

    Returns
    -------
    indptr : ndarray of int32, shape (9n + 1,)
    indices : ndarray of int32, shape (9mw,)
        Row 3i + c of each block holds the w dofs of point i's element; the entries follow
        the data's order (block, point, component, dof).
    """
    m = elem.shape[0]
    w = element_cols.shape[1]
    rows = 3 * n_slots
    indptr = np.zeros(3 * rows + 1, dtype=np.int32)
    indices = np.empty(9 * m * w, dtype=np.int32)
    for d in range(3):
        for p in range(m):
            for c in range(3):
                indptr[d * rows + 3 * slots[p] + c + 1] = w
                base = ((d * m + p) * 3 + c) * w
                for j in range(w):
                    indices[base + j] = element_cols[elem[p], j]
    for r in range(3 * rows):
        indptr[r + 1] += indptr[r]
    return indptr, indices


@njit(cache=True)
def rail_operator_arrays(s, sigma, y, source, grid, svals, line_offset, segments, rotations,
                         lengths, deck_sigma, starts, t_ptr, t_rows, t_vals, ds, slots,
                         n_slots, element_cols):
    """The whole operator of m active contact points on one track in one call: the rail
    points of the five stencil arc lengths (:func:`vehicle_fmu.track._track_points`, the
    kernel of ``TrackLine.points``, with the lateral offset along the frame's y axis, as
    ``DeckInterpolation.rail_points`` forms them), their deck elements (``locate``), then
    :func:`rail_operator_data` and :func:`rail_operator_indices`; the same numbers in the
    same operations as those steps one after the other.

    The track is evaluated once per distinct arc length: ``s`` and ``sigma`` (5k,) are the
    stencil's arc lengths on the track [m] and the deck arc lengths abreast of them [m]
    (``TrackLine.sigma``) of k ≤ m distinct points, and point p takes the track point and σ
    of distinct point ``source[p]`` (m,) (the two wheels of a wheelset share their arc
    length); ``y`` (m,) the points' lateral positions [m]; ``grid``, ``svals``,
    ``line_offset``, ``segments`` the track line's tables (``TrackLine.kernel_tables``);
    the deck, T and CSR arguments are those of :func:`rail_operator_data` and
    :func:`rail_operator_indices`. Returns ``(indptr, indices, data)``, data (3, m, 3, w).
    """
    n5k = s.shape[0]
    k = n5k // 5
    m = y.shape[0]
    kappa, dkappa = np.empty(n5k), np.empty(n5k)
    phi, dphi, ddphi = np.empty(n5k), np.empty(n5k), np.empty(n5k)
    frame_k = np.empty((n5k, 3, 3))
    position_k = np.empty((n5k, 3))
    _track_points(s, grid, svals, line_offset, segments, kappa, dkappa, phi, dphi, ddphi,
                  frame_k, position_k)
    n5 = 5 * m
    frame = np.empty((n5, 3, 3))
    position = np.empty((n5, 3))
    sigma_p = np.empty(n5)
    for b in range(5):
        for p in range(m):
            i = b * m + p
            j = b * k + source[p]
            sigma_p[i] = sigma[j]
            yi = y[p]
            for c in range(3):
                for d in range(3):
                    frame[i, c, d] = frame_k[j, c, d]
                position[i, c] = position_k[j, c] + yi * frame_k[j, c, 1]
    ne = lengths.shape[0]
    elem = np.empty(m, dtype=np.int64)
    for p in range(m):  # searchsorted(side="right") − 1, clipped to the elements
        elem[p] = min(max(_bisect_right(deck_sigma, sigma_p[p]) - 1, 0), ne - 1)
    data = rail_operator_data(elem, sigma_p, position, frame, rotations, lengths, deck_sigma,
                              starts, t_ptr, t_rows, t_vals, ds)
    indptr, indices = rail_operator_indices(elem, slots, n_slots, element_cols)
    return indptr, indices, data


@njit(cache=True)
def one_track_operator(track, s, y, active, line, stencil, ds, grid, svals, line_offset,
                       segments, rotations, lengths, deck_sigma, starts, t_ptr, t_rows, t_vals,
                       element_cols):
    """:func:`rail_operator_arrays` of the active contact points of one point set when they
    all lie on track ``line``, with what it takes formed here from the points themselves.

    ``track``, ``s``, ``y``, ``active`` (n,) are the point set's arrays (int64, float64,
    float64, bool; at least one point active). The active points' arc lengths [m], in slot
    order, give the distinct arc lengths (a point at the arc length of the point before it,
    the other wheel of its wheelset, shares its track point), the stencil's arc lengths
    ``s + stencil[b]·ds`` (block b, ``stencil`` (5,) in steps of ``ds`` [m]) and their
    deck arc lengths σ(s) (:func:`vehicle_fmu.track._sigma`, the kernel of
    ``TrackLine.sigma``): the same numbers as ``TrackLine.sigma`` of the NumPy stencil
    ``s + np.repeat(stencil·ds, k)`` (``tests/unit/test_bridge_speed_rail.py``), for the
    call of :func:`rail_operator_arrays` that this makes with the other arguments as given
    (those of ``line``'s track tables, the deck and T). One call instead of the dozen NumPy
    operations around it: about a third of the build's time (``docs/performance.md``).

    Returns ``(on_line, indptr, indices, data, sigma_min, sigma_max)``: whether every active
    point is on ``line`` (if not, the other values are empty and the caller builds the
    operator otherwise), the operator's arrays, and the smallest and largest deck arc length
    of the points themselves [m] (for the caller's check that they lie on the deck).
    """
    n = s.shape[0]
    m = 0
    for i in range(n):
        if active[i]:
            if track[i] != line:
                return (False, np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32),
                        np.zeros((3, 0, 3, element_cols.shape[1])), 0.0, 0.0)
            m += 1
    act = np.empty(m, dtype=np.int64)
    ya = np.empty(m)
    source = np.empty(m, dtype=np.int64)
    distinct = np.empty(m)
    k = 0
    p = 0
    for i in range(n):
        if active[i]:
            act[p] = i
            ya[p] = y[i]
            if p == 0 or s[i] != distinct[k - 1]:
                distinct[k] = s[i]
                k += 1
            source[p] = k - 1
            p += 1
    s5 = np.empty(5 * k)
    sigma5 = np.empty(5 * k)
    for b in range(5):
        step = stencil[b] * ds
        for j in range(k):
            s5[b * k + j] = distinct[j] + step
            sigma5[b * k + j] = _sigma(s5[b * k + j], grid, svals, line_offset, segments)[0]
    low = sigma5[0]
    high = sigma5[0]
    for j in range(1, k):
        low = min(low, sigma5[j])
        high = max(high, sigma5[j])
    indptr, indices, data = rail_operator_arrays(
        s5, sigma5, ya, source, grid, svals, line_offset, segments, rotations, lengths,
        deck_sigma, starts, t_ptr, t_rows, t_vals, ds, act, n, element_cols)
    return True, indptr, indices, data, low, high
