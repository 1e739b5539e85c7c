"""The rail operator's build and products against the formulation they replace.

The operator build leaves out the zero entries of the element blocks of T, assembles the
CSR structure in a compiled loop and, on a single track, forms the rail points, their
elements and the operator in one compiled call (on several, by selections); the rail
motion, the nodal load and the deck-midpoint monitor are compiled products in SciPy's order
of summation (``bridge_fmu.rail_kernel``). None of this changes a floating-point operation
that contributes to a result, so each is compared bit for bit (``assert_array_equal``) with
the previous implementation, kept here as the reference. (The compiled assembly itself is
checked against the NumPy formulation to round-off in ``test_bridge_operator_kernel.py``.)
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from bridge_fmu.model import BridgeModel, BridgeState
from bridge_fmu.operator_kernel import (
    one_track_operator,
    rail_operator_arrays,
    rail_operator_data,
    rail_operator_indices,
)
from bridge_fmu.parameters import BridgeParameters
from bridge_fmu.rail_operator import (
    _DS,
    _STENCIL,
    _element_blocks,
    _stencil_arc_lengths,
    element_columns,
)
from vehicle_fmu.contact_data import ContactPoints


@pytest.fixture(scope="module")
def model() -> BridgeModel:
    return BridgeModel(BridgeParameters.paper())


def _points(n: int, tracks: tuple[int, ...], seed: int) -> ContactPoints:
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0.5, 200.0, n))
    y = np.where(np.arange(n) % 2 == 0, 0.75, -0.75)
    active = np.ones(n, dtype=bool)
    active[[1, n - 2]] = False
    return ContactPoints(rng.choice(tracks, n), s, rng.uniform(20.0, 40.0, n), y, active)


def _previous_rail_points(interp, track, s, y):
    """DeckInterpolation.rail_points as written before: one selection per track."""
    n = len(s)
    sigma, position, frame = np.empty(n), np.empty((n, 3)), np.empty((n, 3, 3))
    for j in np.unique(track):
        sel = track == j
        line = interp.mesh.tracks[j - 1]
        sigma[sel] = line.sigma(s[sel])
        geometry = line.points(s[sel])
        frame[sel] = geometry.frame
        position[sel] = geometry.position + y[sel, None] * geometry.frame[:, :, 1]
    return sigma, position, frame


def _previous_build(model: BridgeModel, points: ContactPoints):
    """RailOperatorCache._build as written before: σ of the points looked up separately,
    the dense element blocks of T (every entry, zeros included), the CSR arrays assembled
    with NumPy and checked by SciPy. Returns (stacked, n0)."""
    cache = model._operator
    interp = cache._interp
    act = np.flatnonzero(points.active)
    tr, s, y = points.track[act], points.s[act], points.y[act]
    m = len(act)
    elem = interp.locate(interp.track_sigma(tr, s))
    offsets = np.repeat(np.array([0.0, 1.0, 2.0, -1.0, -2.0]) * _DS, m)
    points5 = _previous_rail_points(interp, np.tile(tr, 5), np.tile(s, 5) + offsets,
                                    np.tile(y, 5))
    elem_cols, blocks = _element_blocks(interp, cache._t)
    data = rail_operator_data(elem, *points5, *cache._element_geometry,
                              *element_columns(blocks, keep_zeros=True), _DS)
    width = elem_cols.shape[1]
    cols = np.repeat(elem_cols[elem], 3, axis=0).ravel()
    indptr = np.zeros(3 * len(points) + 1, dtype=np.int64)
    indptr[(3 * act[:, None] + np.arange(3)).ravel() + 1] = width
    np.cumsum(indptr, out=indptr)
    shape = (3 * len(points), cache._t.shape[1])
    blocks3 = [d.ravel() for d in data]
    n_nz = indptr[-1]
    stacked = sp.csr_matrix(
        (np.concatenate(blocks3), np.tile(cols, 3),
         np.concatenate([indptr[:-1], indptr[:-1] + n_nz, indptr + 2 * n_nz])),
        shape=(3 * shape[0], shape[1]))
    return stacked, sp.csr_matrix((blocks3[0], cols, indptr), shape=shape)


def _previous_element_blocks(interp, transformation):
    """_element_blocks as written before: a sparse row selection of T per element."""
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


@pytest.mark.parametrize("params", [
    BridgeParameters.paper(),
    BridgeParameters.simply_supported(20.0, 3e10, 2.0, 1e4, max_element_length=2.0),
], ids=["paper", "simply-supported"])
def test_element_blocks_equal_the_row_selection_loop(params):
    """The element blocks of T gathered from its CSR arrays at once are those of a sparse
    row selection per element, columns and padding included, bit for bit."""
    cache = BridgeModel(params)._operator
    cols, blocks = _element_blocks(cache._interp, cache._t)
    want_cols, want_blocks = _previous_element_blocks(cache._interp, cache._t)
    assert cols.dtype == want_cols.dtype
    np.testing.assert_array_equal(cols, want_cols)
    np.testing.assert_array_equal(blocks, want_blocks)
    assert np.count_nonzero(blocks) == np.count_nonzero(want_blocks) > 0


def test_element_blocks_of_a_non_canonical_transformation():
    """T stored with its rows' entries shuffled, every entry split into two halves and
    explicit zeros (+0.0 and −0.0) among them: the blocks are those of the row selection,
    bit for bit, and T itself is left as it was."""
    cache = BridgeModel(BridgeParameters.paper())._operator
    t = cache._t.tocsr()
    rng = np.random.default_rng(5)
    indptr, indices, data = [0], [], []
    for r in range(t.shape[0]):
        cols = t.indices[t.indptr[r]:t.indptr[r + 1]]
        vals = t.data[t.indptr[r]:t.indptr[r + 1]]
        extra = rng.choice(t.shape[1], 2, replace=False)
        row_cols = np.concatenate([cols, cols, extra])
        row_vals = np.concatenate([vals / 2, vals / 2, [0.0, -0.0]])
        order = rng.permutation(len(row_cols))
        indices += list(row_cols[order])
        data += list(row_vals[order])
        indptr.append(len(indices))
    odd = sp.csr_matrix((np.array(data), np.array(indices), np.array(indptr)), shape=t.shape)
    assert not odd.has_canonical_format
    kept = (odd.indptr.copy(), odd.indices.copy(), odd.data.copy())
    cols, blocks = _element_blocks(cache._interp, odd)
    want_cols, want_blocks = _previous_element_blocks(cache._interp, odd)
    np.testing.assert_array_equal(cols, want_cols)
    assert blocks.tobytes() == want_blocks.tobytes()  # −0.0 included
    for before, now in zip(kept, (odd.indptr, odd.indices, odd.data), strict=True):
        assert before.tobytes() == now.tobytes()


@pytest.mark.parametrize("tracks", [(1,), (2,), (1, 2)])
def test_operator_build_equals_the_previous_assembly(model, tracks):
    """Stacked operator and N, structure and values, bit for bit, on one track (the rail
    points, elements and operator in one compiled call) and on both; the SciPy matrices
    are copies of the operator's read-only arrays."""
    points = _points(30, tracks, seed=len(tracks) + tracks[0])
    op = model._operator._build(points)
    stacked, n0 = _previous_build(model, points)
    for got, want in ((op.stacked, stacked), (op.n0, n0)):
        assert got.shape == want.shape
        np.testing.assert_array_equal(got.indptr, want.indptr)
        np.testing.assert_array_equal(got.indices, want.indices)
        np.testing.assert_array_equal(got.data, want.data)
    np.testing.assert_array_equal(op.indptr, stacked.indptr)
    assert not (op.data.flags.writeable or op.indices.flags.writeable)
    assert not np.shares_memory(op.stacked.data, op.data)


def test_wheels_sharing_an_arc_length_equal_the_previous_assembly(model):
    """Points in pairs at one arc length, left and right (the two wheels of a wheelset, as
    the vehicles place them), with a pair split by an inactive point and a lone point: the
    one-call build, which evaluates the track once per distinct arc length, gives the
    operator of the previous assembly bit for bit."""
    rng = np.random.default_rng(41)
    s = np.repeat(np.sort(rng.uniform(0.5, 200.0, 12)), 2)
    s = np.append(s, 201.0)  # a lone point last
    n = len(s)
    y = np.where(np.arange(n) % 2 == 0, 0.75, -0.75)
    active = np.ones(n, dtype=bool)
    active[[5, 14]] = False
    points = ContactPoints(np.ones(n, dtype=int), s, rng.uniform(20.0, 40.0, n), y, active)
    on = points.s[points.active]
    assert np.count_nonzero(on[1:] == on[:-1]) >= 9  # the shared track points are used
    op = model._operator._build(points)
    stacked, _ = _previous_build(model, points)
    np.testing.assert_array_equal(op.indptr, stacked.indptr)
    np.testing.assert_array_equal(op.indices, stacked.indices)
    assert op.data.tobytes() == stacked.data.tobytes()


def test_no_point_on_the_deck_gives_the_kernels_empty_operator(model):
    """Every slot inactive (a run before the first wheel reaches the bridge): the operator
    built without the compiled kernels has their arrays, dtypes and shapes included, and its
    products are zero."""
    n = 16
    points = ContactPoints(np.ones(n, dtype=int), np.linspace(1.0, 30.0, n),
                           np.full(n, 33.3), np.where(np.arange(n) % 2 == 0, 0.75, -0.75),
                           np.zeros(n, dtype=bool))
    cache = model._operator
    op = cache._build(points)
    empty = np.zeros(0, dtype=np.int64)
    data = rail_operator_data(empty, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3, 3)),
                              *cache._element_geometry, *cache._elem_t, _DS)
    indptr, indices = rail_operator_indices(empty, empty, n, cache._elem_cols)
    for got, want in ((op.indptr, indptr), (op.indices, indices), (op.data, data.reshape(-1))):
        assert got.dtype == want.dtype and got.shape == want.shape
        np.testing.assert_array_equal(got, want)
    assert not (op.data.flags.writeable or op.indptr.flags.writeable)
    assert op.stacked.shape == (9 * n, cache._t.shape[1]) and op.stacked.nnz == 0


def test_single_track_lookup_equals_the_selection_loop(model):
    """rail_points on one track (no selections) and on mixed tracks equal the per-track
    loop bit for bit; an unknown track is refused on either path."""
    interp = model._operator._interp
    rng = np.random.default_rng(31)
    s = rng.uniform(-5.0, 210.0, 50)
    y = rng.uniform(-0.8, 0.8, 50)
    for track in (np.full(50, 2), rng.integers(1, 3, 50)):
        got = interp.rail_points(track, s, y)
        for g, w in zip(got, _previous_rail_points(interp, track, s, y), strict=True):
            np.testing.assert_array_equal(g, w)
    for track in (np.full(50, 3), np.r_[np.ones(49, int), 3]):
        with pytest.raises(ValueError, match="track 3 does not exist"):
            interp.rail_points(track, s, y)


def test_rail_motion_and_load_equal_the_scipy_products(model):
    """rail_kinematics and nodal_load equal the SciPy products of the stacked operator
    with [q, q̇, q̈] (then the convective terms) and of Nᵀ with the masked forces, bit for
    bit, including zeros at inactive slots."""
    points = _points(40, (1, 2), seed=32)
    op = model.rail_operator(points)
    rng = np.random.default_rng(33)
    q, qdot, qddot = (rng.normal(0, s, model.n_dofs) for s in (1e-3, 1e-2, 1.0))
    rail = model.rail_kinematics(points, q, qdot, qddot)
    vel = np.repeat(points.v, 3)
    rows = op.n0.shape[0]
    prod = op.stacked @ np.column_stack([q, qdot, qddot])
    n0, d1, d2 = prod[:rows], prod[rows:2 * rows], prod[2 * rows:]
    want = (n0[:, 0], n0[:, 1] + vel * d1[:, 0],
            n0[:, 2] + 2 * vel * d1[:, 1] + vel**2 * d2[:, 0])
    for got, w in zip((rail.u, rail.v, rail.a), want, strict=True):
        np.testing.assert_array_equal(got, w.reshape(-1, 3)[:, 1:])
    np.testing.assert_array_equal(rail.a[~points.active], 0.0)
    forces = rng.normal(0, 1e5, (len(points), 3))
    masked = np.where(points.active[:, None], forces, 0.0)
    np.testing.assert_array_equal(model.nodal_load(points, forces), op.n0.T @ masked.ravel())


@pytest.mark.parametrize("integrator", ["full", "modal"])
def test_midpoint_motion_equals_deck_displacement(model, integrator):
    """midpoint_motion gives the vertical and radial deck-axis displacement and
    acceleration at mid-length that deck_displacement gives for u and for a, bit for bit."""
    bridge = model if integrator == "full" else BridgeModel(
        BridgeParameters.paper(), integrator="modal", n_modes=12)
    rng = np.random.default_rng(34)
    n = bridge.n_states
    state = BridgeState(0.0, rng.normal(0, 1e-3, n), np.zeros(n), rng.normal(0, 1.0, n))
    sigma = np.array([bridge.midpoint_sigma])
    u = bridge.deck_displacement(state, sigma)[0]
    a = bridge.deck_displacement(state.a, sigma)[0]
    assert bridge.midpoint_motion(state) == (u[2], u[1], a[2], a[1])
    assert abs(u[1]) > 0 and abs(a[2]) > 0


@pytest.mark.parametrize("tracks", [(1,), (1, 2)])
def test_an_active_point_off_the_deck_is_refused(model, tracks):
    """An active point beyond the deck's end is a ValueError naming the deck, on one track
    (the one-call build) and on two; an inactive one there is ignored."""
    points = _points(12, tracks, seed=7)
    s = points.s.copy()
    s[5] = model.params.length + 5.0
    off = ContactPoints(points.track, s, points.v, points.y, points.active)
    assert off.active[5]
    with pytest.raises(ValueError, match="an active contact point lies outside the bridge"):
        model._operator._build(off)
    active = points.active.copy()
    active[5] = False
    parked = ContactPoints(points.track, s, points.v, points.y, active)
    assert model._operator._build(parked).n_rows == 3 * 12  # rows of N: three a point


def test_points_in_the_deck_s_end_elements_equal_the_previous_assembly(model):
    """Points in the first and the last deck element, and at the deck's two ends (within
    the check's tolerance), on one track (the one-call build): the operator of the previous
    assembly bit for bit."""
    interp = model._interp
    line = interp.mesh.tracks[0]
    length = model.params.length
    sigma = np.array([0.0, 1e-4, 1.0, 3.0, length - 3.0, length - 1.0, length - 1e-4,
                      length + 1e-7])
    s = line.s(sigma)
    n = len(s)
    y = np.where(np.arange(n) % 2 == 0, 0.75, -0.75)
    points = ContactPoints(np.ones(n, dtype=int), s, np.full(n, 30.0), y,
                           np.ones(n, dtype=bool))
    elements = interp.locate(interp.track_sigma(points.track, points.s))
    assert elements.min() == 0 and elements.max() == len(interp.element_geometry()[1]) - 1
    op = model._operator._build(points)
    stacked, _ = _previous_build(model, points)
    np.testing.assert_array_equal(op.indptr, stacked.indptr)
    np.testing.assert_array_equal(op.indices, stacked.indices)
    np.testing.assert_array_equal(op.data, stacked.data)


def test_one_track_operator_forms_the_numpy_stencil_and_sigma(model):
    """The one-call build's kernel takes the point set's own arrays: its arc lengths of the
    distinct points, their stencil and σ(s) are those of the NumPy expressions (the
    previous build's), so the operator is ``rail_operator_arrays``' of those bit for bit,
    and its σ range is that of the points themselves. Points on two tracks, or on another
    track than the one named, are left to the caller."""
    cache = model._operator
    rng = np.random.default_rng(53)
    s = np.repeat(np.sort(rng.uniform(0.5, 200.0, 9)), 2)
    n = len(s)
    y = np.where(np.arange(n) % 2 == 0, 0.75, -0.75)
    active = np.ones(n, dtype=bool)
    active[[0, 7]] = False  # the first slot and one wheel of a pair inactive
    points = ContactPoints(np.ones(n, dtype=int), s, np.full(n, 33.3), y, active)
    line = cache._interp._track_line(1)
    rest = (*line.kernel_tables, *cache._element_geometry, *cache._elem_t, cache._elem_cols)
    on_line, indptr, indices, data, low, high = one_track_operator(
        points.track, points.s, points.y, points.active, 1, _STENCIL, _DS, *rest)
    act = np.flatnonzero(active)
    sa = s[act]
    distinct = np.ones(len(act), dtype=bool)
    distinct[1:] = sa[1:] != sa[:-1]
    s5 = _stencil_arc_lengths(sa[distinct])
    sigma5 = line.sigma(s5)
    want = rail_operator_arrays(
        s5, sigma5, y[act], np.cumsum(distinct) - 1, *line.kernel_tables,
        *cache._element_geometry, *cache._elem_t, _DS, act, n, cache._elem_cols)
    assert on_line
    for got, expected in zip((indptr, indices, data), want, strict=True):
        assert got.dtype == expected.dtype and got.tobytes() == expected.tobytes()
    assert (low, high) == (line.sigma(sa).min(), line.sigma(sa).max())
    for track, name in ((np.where(np.arange(n) == 9, 2, 1), 1), (np.ones(n, dtype=int), 2)):
        other = ContactPoints(track, s, points.v, y, active)
        assert not one_track_operator(other.track, other.s, other.y, other.active, name,
                                      _STENCIL, _DS, *rest)[0]
