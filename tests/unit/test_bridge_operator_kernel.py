"""The compiled rail-operator assembly (``bridge_fmu.operator_kernel``) against the NumPy
formulation (``DeckInterpolation.rail_matrices`` with the five-point stencil and the
element blocks of T, as the operator was built before).

Both evaluate the same interpolation in a different order of summation, so they agree to
round-off: the largest difference, relative to each matrix's largest entry, is about 1e-15;
the ∂²N/∂s² difference quotient divides the round-off of the stencil values (~1e-16 of
entries of order 1) by δ² = 1e-4 m², hence the looser limit on it (1e-9 relative, still
far below the 1e-4 change that a shifted point or a wrong sign would give).
"""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from bridge_fmu.rail_operator import _DS
from vehicle_fmu.contact_data import ContactPoints


def _points(length: float, n: int, shift: float) -> ContactPoints:
    rng = np.random.default_rng(11)
    s = np.sort(rng.uniform(0.5, length - 0.5, n)) + shift
    track = rng.integers(1, 3, n)
    y = np.where(np.arange(n) % 2 == 0, 0.75, -0.75)
    active = np.ones(n, dtype=bool)
    active[3] = False  # an inactive slot keeps its rows empty
    return ContactPoints(track, s, np.full(n, 33.3), y, active)


def _numpy_operator(model: BridgeModel, points: ContactPoints) -> list[np.ndarray]:
    cache = model._operator
    interp = cache._interp
    act = np.flatnonzero(points.active)
    tr, s, y = points.track[act], points.s[act], points.y[act]
    m = len(act)
    elem = interp.locate(interp.track_sigma(tr, s))
    offsets = np.repeat(np.array([0.0, 1.0, 2.0, -1.0, -2.0]) * _DS, m)
    stencil, _ = interp.rail_matrices(np.tile(tr, 5), np.tile(s, 5) + offsets, np.tile(y, 5),
                                      np.tile(elem, 5))
    b0, bp, bpp, bm, bmm = stencil.reshape(5, m, 3, 12)
    mats = (b0, (8 * (bp - bm) - (bpp - bmm)) / (12 * _DS),
            (16 * (bp + bm) - (bpp + bmm) - 30 * b0) / (12 * _DS**2))
    full_dofs = interp.element_dofs(elem)  # (m, 12)
    t = cache._t.toarray()
    out = []
    for mat in mats:
        dense = np.zeros((3 * len(points), t.shape[1]))
        for p, slot in enumerate(act):
            dense[3 * slot:3 * slot + 3] = mat[p] @ t[full_dofs[p]]
        out.append(dense)
    return out


@pytest.mark.parametrize("shift", [0.0, 17.3])
def test_compiled_operator_equals_the_numpy_assembly(shift: float) -> None:
    model = BridgeModel(BridgeParameters.paper())
    points = _points(model.params.length - 20.0, 24, shift)
    op = model._operator._build(points)
    reference = _numpy_operator(model, points)
    limits = (1e-12, 1e-12, 1e-9)
    for got, want, limit in zip((op.n0, op.d1, op.d2), reference, limits, strict=True):
        scale = np.max(np.abs(want))
        assert scale > 0
        assert np.max(np.abs(got.toarray() - want)) < limit * scale
    stacked = op.stacked.toarray()
    n = op.n0.shape[0]
    for k, part in enumerate((op.n0, op.d1, op.d2)):
        np.testing.assert_array_equal(stacked[k * n:(k + 1) * n], part.toarray())
    assert not stacked[9:12].any() and not stacked[n + 9:n + 12].any()  # inactive slot 4
