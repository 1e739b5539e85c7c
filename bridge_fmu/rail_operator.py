"""Sparse interpolation operators of a set of contact points on the independent dofs.

For n contact points, N (3n × n_dofs) maps the independent nodal dofs q to the rail-head
displacement components (x_T, y_T, z_T) of each point; Nᵀ maps rail forces to the consistent
nodal load. ∂N/∂s and ∂²N/∂s² give the convective terms of the rail kinematics. Operators
are cached per point set, since a coupled step evaluates the same end-of-step points in
every iteration.

The points move every macro step, so building an operator is on the hot path. The map T
from independent to full dofs touches at most 12 independent dofs per deck element; its
rows of each element are kept as a dense block (12 × 12, padded with zero columns), so
that an operator is the batched product of the (3 × 12) element interpolations with these
blocks, written straight into CSR arrays (no sparse–sparse product).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from bridge_fmu.deck_interpolation import DeckInterpolation
from bridge_fmu.operator_kernel import rail_operator_data
from vehicle_fmu.contact_data import ContactPoints

__all__ = ["RailOperator", "RailOperatorCache"]

#: Step in arc length [m] of the five-point central differences for ∂N/∂s and ∂²N/∂s². The
#: element is held fixed, so they act on smooth functions of s, polynomial (of degree ≤ 4)
#: up to the slow rotation of the track frame: exact but for terms of order (δ/R)⁴.
_DS = 1.0e-2


@dataclass(frozen=True)
class RailOperator:
    """Interpolation of one set of contact points on the independent dofs.

    Attributes
    ----------
    stacked
        [N; ∂N/∂s; ∂²N/∂s²], sparse (9n, n_dofs): one sparse product gives all three.
    n0
        N, its first 3n rows: row 3i + c is rail displacement component c ∈ (x_T, y_T,
        z_T) of point i per dof; its transpose maps rail forces to loads. Rows of inactive
        points are empty.
    d1, d2
        ∂N/∂s and ∂²N/∂s² [1/m, 1/m²], same layout (convective terms of the kinematics),
        the next 3n rows each (sliced when first asked for).
    """

    stacked: sp.csr_matrix
    n0: sp.csr_matrix

    @cached_property
    def d1(self) -> sp.csr_matrix:
        rows = self.n0.shape[0]
        return self.stacked[rows:2 * rows]

    @cached_property
    def d2(self) -> sp.csr_matrix:
        rows = self.n0.shape[0]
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
        self._elem_cols, self._elem_t = _element_blocks(interp, self._t)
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

    def _check_on_deck(self, sigma: NDArray) -> None:
        tol = 1e-6 * self._length + 1e-9
        if len(sigma) and (sigma.min() < -tol or sigma.max() > self._length + tol):
            raise ValueError("an active contact point lies outside the bridge "
                             f"(sigma in [{sigma.min():.3f}, {sigma.max():.3f}] m, deck "
                             f"0..{self._length} m)")

    def _build(self, points: ContactPoints) -> RailOperator:
        act = np.flatnonzero(points.active)
        tr, s, y = points.track[act], points.s[act], points.y[act]
        m = len(act)
        sigma = self._interp.track_sigma(tr, s)
        self._check_on_deck(sigma)
        elem = self._interp.locate(sigma)
        offsets = np.repeat(np.array([0.0, 1.0, 2.0, -1.0, -2.0]) * _DS, m)
        points5 = self._interp.rail_points(np.tile(tr, 5), np.tile(s, 5) + offsets,
                                           np.tile(y, 5))
        data = rail_operator_data(elem, *points5, *self._element_geometry, self._elem_t, _DS)
        width = self._elem_cols.shape[1]
        cols = np.repeat(self._elem_cols[elem], 3, axis=0).ravel()
        indptr = np.zeros(3 * len(points) + 1, dtype=np.int64)
        rows = (3 * act[:, None] + np.arange(3)).ravel()
        indptr[rows + 1] = width
        np.cumsum(indptr, out=indptr)
        shape = (3 * len(points), self._t.shape[1])
        data = [d.ravel() for d in data]
        n_nz = indptr[-1]
        stacked = sp.csr_matrix(
            (np.concatenate(data), np.tile(cols, 3),
             np.concatenate([indptr[:-1], indptr[:-1] + n_nz, indptr + 2 * n_nz])),
            shape=(3 * shape[0], shape[1]))
        return RailOperator(stacked, sp.csr_matrix((data[0], cols, indptr), shape=shape))


def _element_blocks(interp: DeckInterpolation, transformation: sp.csr_matrix
                    ) -> tuple[NDArray, NDArray]:
    """Independent dofs of each deck element and the rows of T on them.

    Returns
    -------
    cols : ndarray of int, shape (n_elements, w)
        Independent dof indices reached from each element's 12 full dofs, padded by
        repeating the first one (w the largest count).
    blocks : ndarray, shape (n_elements, 12, w)
        T[element dofs, cols]; padding columns are zero.
    """
    dofs = interp.element_dofs(np.arange(interp.mesh.n_deck_elements))
    per_elem = [transformation[d] for d in dofs]
    used = [np.unique(rows.indices) for rows in per_elem]
    width = max(1, max(len(u) for u in used))
    cols = np.zeros((len(dofs), width), dtype=np.int64)
    blocks = np.zeros((len(dofs), dofs.shape[1], width))
    for e, (rows, u) in enumerate(zip(per_elem, used, strict=True)):
        if len(u):
            cols[e, :len(u)], cols[e, len(u):] = u, u[0]
            blocks[e, :, :len(u)] = rows[:, u].toarray()
    return cols, blocks
