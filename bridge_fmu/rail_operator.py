"""Sparse interpolation operators of a set of contact points on the independent dofs.

For n contact points, N (3n × n_dofs) maps the independent nodal dofs q to the rail-head
displacement components (x_T, y_T, z_T) of each point; Nᵀ maps rail forces to the consistent
nodal load. ∂N/∂s and ∂²N/∂s² give the convective terms of the rail kinematics. Operators
are cached per point set, since a coupled step evaluates the same end-of-step points in
every iteration.

The points move every macro step, so building an operator is on the hot path. The map T
from independent to full dofs touches at most 12 independent dofs per deck element; its
rows of each element are kept as a block (12 × w, padded with zero columns) stored by
columns without its zero entries (most of T is the identity), so that an operator is the
batched product of the (3 × 12) element interpolations with these blocks, written straight
into CSR arrays (no sparse–sparse product, no SciPy matrix unless one is asked for).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from bridge_fmu.deck_interpolation import DeckInterpolation
from bridge_fmu.operator_kernel import (
    one_track_operator,
    rail_operator_data,
    rail_operator_indices,
)
from vehicle_fmu.contact_data import ContactPoints

__all__ = ["RailOperator", "RailOperatorCache", "element_columns"]

#: Step in arc length [m] of the five-point central differences for ∂N/∂s and ∂²N/∂s². The
#: element is held fixed, so they act on smooth functions of s, polynomial (of degree ≤ 4)
#: up to the slow rotation of the track frame: exact but for terms of order (δ/R)⁴.
_DS = 1.0e-2

#: The stencil's arc lengths in steps of :data:`_DS` from the point, in the order of the five
#: blocks of the stencil arrays (the point, s + δ, s + 2δ, s − δ, s − 2δ).
_STENCIL = np.array([0.0, 1.0, 2.0, -1.0, -2.0])


@dataclass(frozen=True, eq=False)
class RailOperator:
    """Interpolation of one set of contact points on the independent dofs.

    Built as the CSR arrays of the stacked operator, which the compiled products of
    :mod:`bridge_fmu.rail_kernel` read; the SciPy matrices are made from copies of them when
    first asked for (a coupled step uses none).

    Attributes
    ----------
    indptr, indices, data
        CSR arrays (read-only) of the stacked operator [N; ∂N/∂s; ∂²N/∂s²] (9n rows).
    n_dofs
        Number of columns (independent dofs).
    stacked
        The stacked operator, sparse (9n, n_dofs): one sparse product gives all three.
    n0
        N, its first 3n rows: row 3i + c is rail displacement component c ∈ (x_T, y_T,
        z_T) of point i per dof; its transpose maps rail forces to loads. Rows of inactive
        points are empty.
    d1, d2
        ∂N/∂s and ∂²N/∂s² [1/m, 1/m²], same layout (convective terms of the kinematics),
        the next 3n rows each (sliced when first asked for).
    """

    indptr: NDArray
    indices: NDArray
    data: NDArray
    n_dofs: int

    @property
    def n_rows(self) -> int:
        """Rows of N: three per contact point."""
        return (len(self.indptr) - 1) // 3

    @cached_property
    def stacked(self) -> sp.csr_matrix:
        return sp.csr_matrix((self.data.copy(), self.indices.copy(), self.indptr.copy()),
                             shape=(3 * self.n_rows, self.n_dofs))

    @cached_property
    def n0(self) -> sp.csr_matrix:
        rows = self.n_rows
        nnz = self.indptr[rows]
        return sp.csr_matrix((self.data[:nnz].copy(), self.indices[:nnz].copy(),
                              self.indptr[:rows + 1].copy()), shape=(rows, self.n_dofs))

    @cached_property
    def d1(self) -> sp.csr_matrix:
        rows = self.n_rows
        return self.stacked[rows:2 * rows]

    @cached_property
    def d2(self) -> sp.csr_matrix:
        rows = self.n_rows
        return self.stacked[2 * rows:]


class RailOperatorCache:
    """Builds and caches :class:`RailOperator` for point sets on one bridge.

    Parameters
    ----------
    interp
        Deck interpolation of the mesh.
    transformation
        T, full dofs from independent dofs (sparse).
    deck_length
        Deck length [m]; active points must lie within it (1e-6 relative).
    size
        Number of point sets kept (least recently used dropped first).
    """

    def __init__(
        self, interp: DeckInterpolation, transformation: sp.spmatrix, deck_length: float,
        size: int = 16,
    ) -> None:
        self._interp = interp
        self._t = transformation.tocsr()
        self._elem_cols, blocks = _element_blocks(interp, self._t)
        self._elem_cols = self._elem_cols.astype(np.int32)
        self._elem_t = element_columns(blocks)
        self._element_geometry = interp.element_geometry()
        self._length = float(deck_length)
        self._size = int(size)
        self._cache: OrderedDict[bytes, RailOperator] = OrderedDict()

    def __call__(self, points: ContactPoints) -> RailOperator:
        """The operator of ``points`` (built and checked on first use)."""
        key = b"".join(np.ascontiguousarray(x).tobytes()
                       for x in (points.track, points.s, points.y, points.active))
        op = self._cache.get(key)
        if op is None:
            op = self._build(points)
            self._cache[key] = op
            if len(self._cache) > self._size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return op

    def _check_on_deck(self, low: float, high: float) -> None:
        """ValueError unless the deck arc lengths ``low`` … ``high`` [m] of the active points
        lie on the deck (to 1e-6 of its length)."""
        tol = 1e-6 * self._length + 1e-9
        if low < -tol or high > self._length + tol:
            raise ValueError("an active contact point lies outside the bridge "
                             f"(sigma in [{low:.3f}, {high:.3f}] m, deck "
                             f"0..{self._length} m)")

    def _build(self, points: ContactPoints) -> RailOperator:
        act = np.flatnonzero(points.active)
        if not len(act):  # no point on the deck: the empty operator, without the kernels
            indptr = np.zeros(9 * len(points) + 1, dtype=np.int32)
            indices = np.zeros(0, dtype=np.int32)
            data = np.zeros((3, 0, 3, self._elem_cols.shape[1]))
            return self._operator_of(indptr, indices, data, len(points))
        first = int(points.track[act[0]])
        line = self._interp._track_line(first)
        # one track (the common case): the rest in one compiled call, the track evaluated
        # once per distinct arc length (the two wheels of a wheelset share theirs)
        on_line, indptr, indices, data, low, high = one_track_operator(
            points.track, points.s, points.y, points.active, first, _STENCIL, _DS,
            *line.kernel_tables, *self._element_geometry, *self._elem_t, self._elem_cols)
        if on_line:
            self._check_on_deck(low, high)
        else:
            tr, s, y = points.track[act], points.s[act], points.y[act]
            m = len(act)
            s5 = _stencil_arc_lengths(s)
            points5 = self._interp.rail_points(_five(tr), s5, _five(y))
            sigma = points5[0][:m]
            self._check_on_deck(float(sigma.min()), float(sigma.max()))
            elem = self._interp.locate(sigma)
            data = rail_operator_data(elem, *points5, *self._element_geometry, *self._elem_t,
                                      _DS)
            indptr, indices = rail_operator_indices(elem, act, len(points), self._elem_cols)
        return self._operator_of(indptr, indices, data, len(points))

    def _operator_of(self, indptr: NDArray, indices: NDArray, data: NDArray,
                     n_points: int) -> RailOperator:
        """The read-only :class:`RailOperator` of these CSR arrays (data (3, m, 3, w))."""
        if data.size >= 2**31:
            raise ValueError(f"too many contact points for one operator: {n_points}")
        arrays = (indptr, indices, data.reshape(-1))
        for x in arrays:
            x.flags.writeable = False
        return RailOperator(*arrays, self._t.shape[1])


def _stencil_arc_lengths(s: NDArray) -> NDArray:
    """The stencil's arc lengths [m] of points at ``s`` (m,), (5m,): block b holds
    ``s + _STENCIL[b]·δ``."""
    return _five(s) + np.repeat(_STENCIL * _DS, len(s))


def _five(x: NDArray) -> NDArray:
    """Five copies of ``x`` (m,) one after the other, (5m,): ``np.tile(x, 5)`` in a third
    of its time."""
    return np.concatenate((x, x, x, x, x))


def _element_blocks(interp: DeckInterpolation, transformation: sp.csr_matrix
                    ) -> tuple[NDArray, NDArray]:
    """Independent dofs of each deck element and the rows of T on them.

    Returns
    -------
    cols : ndarray of int, shape (n_elements, w)
        Independent dof indices reached from each element's 12 full dofs, ascending, padded
        by repeating the first one (w the largest count).
    blocks : ndarray, shape (n_elements, 12, w)
        T[element dofs, cols]; padding columns are zero.

    The entries of the elements' rows are gathered from T's CSR arrays at once (one pass
    over the (element, row, entry) triples), not by a sparse row selection per element.
    """
    t = transformation.tocsr(copy=True)  # the caller's T is left as it is
    t.sum_duplicates()  # one entry per (row, column), as the dense rows of T
    dofs = interp.element_dofs(np.arange(interp.mesh.n_deck_elements))
    n_elem, n_rows = dofs.shape
    first, counts = t.indptr[dofs].ravel(), np.diff(t.indptr)[dofs].ravel()
    total = int(counts.sum())
    # position of every entry of the rows (element-major, row by row, stored order)
    entry = np.repeat(first - np.cumsum(counts) + counts, counts) + np.arange(total)
    element = np.repeat(np.arange(n_elem), counts.reshape(n_elem, n_rows).sum(axis=1))
    row = np.repeat(np.tile(np.arange(n_rows), n_elem), counts)
    column = t.indices[entry].astype(np.int64)
    pairs, where = np.unique(element * t.shape[1] + column, return_inverse=True)
    used_element = pairs // t.shape[1]
    per_element = np.bincount(used_element, minlength=n_elem)
    width = max(1, int(per_element.max(initial=0)))
    starts = np.cumsum(per_element) - per_element
    slot = np.arange(len(pairs)) - starts[used_element]  # place in its element's columns
    cols = np.zeros((n_elem, width), dtype=np.int64)
    cols[used_element, slot] = pairs % t.shape[1]
    has = per_element > 0
    pad = np.arange(width)[None, :] >= per_element[:, None]
    cols[pad & has[:, None]] = np.repeat(cols[has, 0], width - per_element[has])
    blocks = np.zeros((n_elem, n_rows, width))
    blocks[element, row, slot[where]] = t.data[entry] + 0.0  # a stored −0.0 as toarray gives it
    return cols, blocks


def element_columns(blocks: NDArray, keep_zeros: bool = False
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """The element blocks of T by columns, without their zero entries.

    Parameters
    ----------
    blocks
        T[element dofs, cols] of each element, shape (ne, 12, w) (:func:`_element_blocks`).
    keep_zeros
        Keep every entry (the dense blocks in the same layout).

    Returns
    -------
    ptr : ndarray of int, shape (ne, w + 1)
        Column j of element e is entries ``ptr[e, j] .. ptr[e, j + 1] − 1``.
    rows : ndarray of int
        Element dof (0..11, ascending within a column) of each entry.
    values : ndarray
        The entries.
    """
    keep = np.ones(blocks.shape, dtype=bool) if keep_zeros else blocks != 0.0
    by_column = np.transpose(keep, (0, 2, 1))  # (ne, w, 12): entries in column order
    counts = by_column.sum(axis=2).ravel()
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    ptr = np.column_stack([ptr[:-1].reshape(blocks.shape[0], -1),
                           ptr[blocks.shape[2]::blocks.shape[2]]])
    _, _, rows = np.nonzero(by_column)
    values = np.transpose(blocks, (0, 2, 1))[by_column]
    return np.ascontiguousarray(ptr), rows.astype(np.int64), np.ascontiguousarray(values)
