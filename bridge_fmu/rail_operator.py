"""Sparse interpolation operators of a set of contact points on the independent dofs.

For n contact points, N (3n × n_dofs) maps the independent nodal dofs q to the rail-head
displacement components (x_T, y_T, z_T) of each point; Nᵀ maps rail forces to the consistent
nodal load. ∂N/∂s and ∂²N/∂s² give the convective terms of the rail kinematics. Operators
are cached per point set, since a coupled step evaluates the same end-of-step points in
every iteration.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from bridge_fmu.deck_interpolation import DeckInterpolation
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
    n0
        N, sparse (3n, n_dofs): row 3i + c is rail displacement component
        c ∈ (x_T, y_T, z_T) of point i per dof; its transpose maps rail forces to loads.
        Rows of inactive points are empty.
    d1, d2
        ∂N/∂s and ∂²N/∂s² [1/m, 1/m²], same layout (convective terms of the kinematics).
    """

    n0: sp.csr_matrix
    d1: sp.csr_matrix
    d2: sp.csr_matrix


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
        stencil, _ = self._interp.rail_matrices(np.tile(tr, 5), np.tile(s, 5) + offsets,
                                                np.tile(y, 5), np.tile(elem, 5))
        b0, bp, bpp, bm, bmm = stencil.reshape(5, m, 3, 12)
        mats = (b0, (8 * (bp - bm) - (bpp - bmm)) / (12 * _DS),
                (16 * (bp + bm) - (bpp + bmm) - 30 * b0) / (12 * _DS**2))
        dofs = self._interp.element_dofs(elem)
        rows = np.broadcast_to((3 * act)[:, None, None] + np.arange(3)[None, :, None],
                               b0.shape).ravel()
        cols = np.broadcast_to(dofs[:, None, :], b0.shape).ravel()
        shape = (3 * len(points), self._t.shape[0])
        return RailOperator(*(
            (sp.csr_matrix((mat.ravel(), (rows, cols)), shape=shape) @ self._t).tocsr()
            for mat in mats
        ))
