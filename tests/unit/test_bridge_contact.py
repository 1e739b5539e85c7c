"""Contact-point loads and rail kinematics of the curved bridge: virtual work, total time
derivatives along moving points, and the compliance of one step (at the active points only,
``BridgeModel.packed_rail_compliance`` and ``FullIntegrator.operator_compliance``: the
derivative of ``step_packed`` with inactive points among the active ones, the compiled sums
against the sparse products they replace, the solves of large models)."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import bridge_fmu.newmark as newmark
from bridge_fmu.model import BridgeModel, BridgeStepError
from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import ContactPoints


@pytest.fixture(scope="module")
def paper() -> BridgeParameters:
    return BridgeParameters.paper()


@pytest.fixture(scope="module")
def full(paper) -> BridgeModel:
    return BridgeModel(paper)


@pytest.fixture(scope="module")
def modal(paper) -> BridgeModel:
    return BridgeModel(paper, integrator="modal", n_modes=40)


def _points(rng, n=12, speed=33.33):
    track = rng.integers(1, 3, n)
    s = rng.uniform(5.0, 200.0, n)
    y = rng.choice([0.75, -0.75], n)
    return ContactPoints(track, s, np.full(n, speed), y, np.ones(n, bool))


def test_virtual_work_of_loads_and_rail_displacements(full):
    """Σ F·u_rail equals load·q to round-off (the rail interpolation is the transpose of
    the load operator); relative tolerance 1e-12 of the work magnitude."""
    rng = np.random.default_rng(1)
    pts = _points(rng)
    forces = rng.normal(size=(len(pts), 3)) * 1e5
    q = rng.normal(size=full.n_dofs) * 1e-3
    work_rail = np.sum(forces * full.rail_displacement(pts, q))
    work_nodal = full.nodal_load(pts, forces) @ q
    scale = np.sum(np.abs(forces * full.rail_displacement(pts, q)))
    assert abs(work_rail - work_nodal) <= 1e-12 * scale


def test_rail_motion_of_a_rigid_body_motion_of_the_deck(paper):
    """Every node of the paper bridge moved as one rigid body, u = c + θ × (x − x0) with the
    nodal rotations θ: the rail-head displacement the deck interpolation gives at random
    points of both tracks is that rigid motion at the rail-head point (position from the
    track geometry, not from the deck mesh), in the track frame, to round-off (1e-12 of its
    size). This checks the geometry of the load and rail operator on the curved, canted deck
    (chords, stations, eccentricity, rail height, cant) against an independent value."""
    from bridge_fmu.deck_interpolation import DeckInterpolation
    from bridge_fmu.mesh import build_mesh

    mesh = build_mesh(paper)
    deck = DeckInterpolation(mesh)
    rng = np.random.default_rng(0)
    rotation, origin, shift = (rng.normal(size=3) * 1e-3, rng.normal(size=3) * 50,
                               rng.normal(size=3) * 1e-3)
    nodal = np.zeros(6 * len(mesh.nodes))
    for i, x in enumerate(mesh.nodes):
        nodal[6 * i:6 * i + 3] = shift + np.cross(rotation, x - origin)
        nodal[6 * i + 3:6 * i + 6] = rotation
    n = 50
    track, s = rng.integers(1, 3, n), rng.uniform(0.0, 205.0, n)
    y = rng.choice([0.75, -0.75], n)
    matrices, elements = deck.rail_matrices(track, s, y)
    _, position, frame = deck.rail_points(track, s, y)
    rail = np.einsum("nij,nj->ni", matrices, nodal[deck.element_dofs(elements)])
    expected = np.einsum("nji,nj->ni", frame, shift + np.cross(rotation, position - origin))
    assert np.abs(expected).max() > 1e-3
    np.testing.assert_allclose(rail, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_load_resultant_includes_eccentricity_moment(full, paper):
    """A rail force normal to the canted track plane at offset e and height h does the work
    F·(e·cos φ − h·sin φ) in a unit rotation of the cross-sections about the deck tangent
    (nodal field θ = tangent at every deck node, u = 0). The nodal tangents differ from the
    element chords by up to L_e/(2R) ≈ 1.3e-3 rad; the work differs from the expected one in
    the second order of that angle, (L_e/(2R))² ≈ 1.7e-6 (measured 4e-7 here, up to 8e-7 at
    other positions), which bounds the relative error."""
    s_mid = 100.0
    pts = ContactPoints([1], [s_mid], [0.0], [0.0], [True])
    force = np.array([[0.0, 0.0, -1.0e5]])
    q_full = np.zeros(full.mesh.transformation.shape[0])
    nd = full.mesh.n_deck_nodes
    tang = full.mesh.deck_frames[:, :, 0]
    for k in range(3):
        q_full[6 * np.arange(nd) + 3 + k] = tang[:, k]
    t = full.mesh.transformation
    q = np.linalg.lstsq(t[: 6 * nd].toarray(), q_full[: 6 * nd], rcond=None)[0]
    cant = paper.cant
    e = paper.track_offsets[0]
    z_t = np.array([0.0, np.sin(cant), np.cos(cant)])
    y_h = e  # lateral position of the track centre line
    h = paper.rail_height
    expected = -1.0e5 * (z_t[2] * y_h - z_t[1] * h)
    assert full.nodal_load(pts, force) @ q == pytest.approx(expected, rel=2e-6)


def test_rail_kinematics_are_total_time_derivatives(full):
    """v_rail and a_rail equal five-point central differences of u_rail(t) = N(s(t))·q(t)
    along points moving at 33 m/s with q(t) quadratic in t. dt = 1e-4 s keeps every point in
    its element (with this seed: a point crossing a node meets the jump of the twist's slope,
    docs/bridge.md); u_rail(t) is then a polynomial of degree ≤ 5 in t up to the frame
    rotation, so the truncation is ~dt⁴ and round-off (~1e-19/dt² for a) sets the
    tolerances: measured 1.7e-12 (v) and 9e-10 (a) of the largest value, bounded at 1e-10
    and 1e-7."""
    rng = np.random.default_rng(2)
    pts0 = _points(rng, n=8)
    q0, q1, q2 = (rng.normal(size=full.n_dofs) * 1e-3 for _ in range(3))

    def q_at(t):
        return q0 + q1 * t + 0.5 * q2 * t**2

    def u_at(t):
        p = ContactPoints(pts0.track, pts0.s + pts0.v * t, pts0.v, pts0.y, pts0.active)
        return full.rail_displacement(p, q_at(t))[:, 1:]

    dt = 1e-4
    rail = full.rail_kinematics(pts0, q0, q1, q2)
    up, upp, um, umm, u0 = (u_at(k * dt) for k in (1, 2, -1, -2, 0))
    v_fd = (8 * (up - um) - (upp - umm)) / (12 * dt)
    a_fd = (16 * (up + um) - (upp + umm) - 30 * u0) / (12 * dt**2)
    np.testing.assert_allclose(rail.u, u_at(0.0), rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(rail.v, v_fd, rtol=0, atol=1e-10 * np.abs(v_fd).max())
    np.testing.assert_allclose(rail.a, a_fd, rtol=0, atol=1e-7 * np.abs(a_fd).max())
    # the convective terms matter: without them the velocity would be off by far more
    assert np.abs(full.rail_kinematics(pts0, q0, q1 * 0, q2).v).max() > 1e-3 * np.abs(v_fd).max()
    # along the track: the rail material's velocity at the point, d/dt of u_x at fixed s
    # (q linear + quadratic in t: the central difference is exact but for round-off)
    def ux_at(t):
        return full.rail_displacement(pts0, q_at(t))[:, 0]

    vx_fd = (8 * (ux_at(dt) - ux_at(-dt)) - (ux_at(2 * dt) - ux_at(-2 * dt))) / (12 * dt)
    assert np.abs(vx_fd).max() > 1e-4
    np.testing.assert_allclose(rail.vx, vx_fd, rtol=0, atol=1e-10 * np.abs(vx_fd).max())
    # the rail's yaw: ∂u_y/∂s at fixed t, by the same stencil in s (ds = 1 mm keeps every
    # point in its element; truncation ~ds⁴·u⁽⁵⁾, round-off ~1e-16·|u|/ds)
    def uy_at(ds):
        p = ContactPoints(pts0.track, pts0.s + ds, pts0.v, pts0.y, pts0.active)
        return full.rail_displacement(p, q0)[:, 1]

    ds = 1e-3
    yaw_fd = (8 * (uy_at(ds) - uy_at(-ds)) - (uy_at(2 * ds) - uy_at(-2 * ds))) / (12 * ds)
    assert np.abs(yaw_fd).max() > 1e-5
    np.testing.assert_allclose(rail.yaw, yaw_fd, rtol=0, atol=1e-8 * np.abs(yaw_fd).max())


@pytest.mark.parametrize("which", ["full", "modal"])
def test_rail_compliance_matches_finite_differences_of_step(which, full, modal):
    """The step is linear in the forces, so a force perturbation of 1 kN reproduces the
    compliance to round-off (relative 1e-7 of the largest entry)."""
    model = full if which == "full" else modal
    rng = np.random.default_rng(3)
    pts = _points(rng, n=4)
    h = 0.005
    state = model.initial_state()
    forces = rng.normal(size=(4, 3)) * 1e5
    for _ in range(3):
        state, _ = model.step(state, h, pts, forces, np.array([0.5, -0.3, 0.2]))
    base_f = rng.normal(size=(4, 3)) * 1e5
    g = np.array([0.1, 0.2, -0.1])
    _, rail0 = model.step(state, h, pts, base_f, g)
    cu, cv, ca, cvx, cyaw = model.rail_compliance(state, h, pts, derivatives=True)
    assert np.abs(cvx).max() > 1e-3 * np.abs(cv).max()  # Fx moves the rail along the track
    eps = 1e3
    for col in range(12):
        f = base_f.copy()
        f.flat[col] += eps
        _, rail = model.step(state, h, pts, f, g)
        for comp, name in ((cu, "u"), (cv, "v"), (ca, "a"), (cvx, "vx"), (cyaw, "yaw")):
            fd = getattr(rail, name) - getattr(rail0, name)
            np.testing.assert_allclose(comp[:, col], fd.ravel() / eps,
                                       atol=1e-7 * np.abs(comp).max())
    assert np.array_equal(model.rail_compliance(state, h, pts), cu)


def test_inactive_points_carry_no_load_and_get_zero_motion(full):
    """An inactive point (even off the bridge) changes nothing and reads zeros."""
    rng = np.random.default_rng(4)
    pts = _points(rng, n=3)
    act = ContactPoints(np.r_[pts.track, 1], np.r_[pts.s, 500.0], np.r_[pts.v, 30.0],
                        np.r_[pts.y, 0.75], np.r_[pts.active, False])
    forces = rng.normal(size=(3, 3)) * 1e5
    state = full.initial_state()
    s1, r1 = full.step(state, 0.01, pts, forces, np.zeros(3))
    s2, r2 = full.step(state, 0.01, act, np.vstack([forces, [1e6, 1e6, 1e6]]), np.zeros(3))
    np.testing.assert_array_equal(s1.u, s2.u)
    np.testing.assert_array_equal(r2.u[3], 0.0)
    np.testing.assert_array_equal(r1.u, r2.u[:3])


def test_active_point_off_the_deck_is_rejected(full):
    """An active point beyond the deck end is a caller error (ValueError naming σ)."""
    pts = ContactPoints([1], [250.0], [30.0], [0.75], [True])
    with pytest.raises(ValueError, match="outside the bridge"):
        full.nodal_load(pts, np.zeros((1, 3)))


def test_state_is_a_value_and_model_is_unchanged_by_stepping(full):
    """States survive deepcopy and pickle; stepping twice from one state gives identical
    results (the model holds no hidden dynamic state)."""
    rng = np.random.default_rng(5)
    pts = _points(rng, n=3)
    forces = rng.normal(size=(3, 3)) * 1e5
    s0 = full.initial_state()
    a, _ = full.step(s0, 0.01, pts, forces, np.ones(3))
    b, _ = full.step(copy.deepcopy(s0), 0.01, pts, forces, np.ones(3))
    c = pickle.loads(pickle.dumps(a))
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.u, c.u)
    assert a.t == pytest.approx(0.01)


@pytest.mark.parametrize("which", ["full", "modal"])
def test_initial_state_acceleration_balances_initial_loads(which, full, modal):
    """At rest under initial rail forces and ground acceleration, M·a0 = F (full) or
    a0 = Φᵀ·F (modal, mass-normalised modes), to round-off of the summation order."""
    model = full if which == "full" else modal
    rng = np.random.default_rng(6)
    pts = _points(rng, n=4)
    forces = rng.normal(size=(4, 3)) * 1e5
    ag = np.array([0.3, -0.2, 0.1])
    state = model.initial_state(pts, forces, ag)
    load = model.nodal_load(pts, forces) + model.ground_load(ag)
    if which == "full":
        np.testing.assert_allclose(model.mass @ state.a, load, atol=1e-8 * np.abs(load).max())
    else:
        expected = model.modal_shapes.T @ load
        np.testing.assert_allclose(state.a, expected, atol=1e-12 * np.abs(expected).max())


def test_non_finite_forces_raise_with_the_time(full):
    """A NaN force on an active point raises BridgeStepError naming the end-of-step time."""
    pts = ContactPoints([1], [50.0], [30.0], [0.75], [True])
    with pytest.raises(BridgeStepError, match=r"t = 0\.01"):
        full.step(full.initial_state(), 0.01, pts, np.array([[np.nan, 0, 0]]), np.zeros(3))


def test_a_non_finite_contact_speed_raises_with_the_time(full):
    """A NaN speed ṡ of an active point (the rail velocity and acceleration follow the point
    with it) raises BridgeStepError, as a NaN force does; it had given NaN rail motion."""
    state = full.step(full.initial_state(), 0.01, ContactPoints([1], [50.0], [30.0], [0.75],
                                                                [True]),
                      np.array([[0.0, 0.0, -7e4]]), np.zeros(3))[0]
    pts = ContactPoints.trusted(np.array([1]), np.array([50.3]), np.array([np.nan]),
                                np.array([0.75]), np.array([True]))
    with pytest.raises(BridgeStepError, match=r"t = 0\.02 s gave non-finite rail motion"):
        full.step(state, 0.01, pts, np.array([[0.0, 0.0, -7e4]]), np.zeros(3))


def _points_with_inactive(rng, n: int, inactive: list[int]) -> ContactPoints:
    """Random points on both tracks, those of ``inactive`` off the bridge (s = 500 m)."""
    active = np.ones(n, bool)
    active[inactive] = False
    s = np.where(active, rng.uniform(5.0, 200.0, n), 500.0)
    return ContactPoints(rng.integers(1, 3, n), s, rng.uniform(25.0, 40.0, n),
                         rng.choice([0.75, -0.75], n), active)


@pytest.mark.parametrize("which", ["full", "modal"])
def test_packed_compliance_is_the_derivative_of_step_packed(which, full, modal):
    """Inactive points between active ones: a 1 kN perturbation of each active force
    component changes ``step_packed``'s rail motion by the compliance's column (the step is
    linear in the forces: to 1e-7 of the largest entry, round-off of the difference); the
    rows and columns of the inactive points are zero."""
    model = full if which == "full" else modal
    rng = np.random.default_rng(11)
    pts = _points_with_inactive(rng, 6, inactive=[1, 4])
    h = 0.005
    ground = np.array([0.3, -0.2, 0.1])
    state = model.initial_state()
    for _ in range(2):
        state, _ = model.step_packed(state, h, pts, rng.normal(size=(6, 3)) * 1e5, ground)
    forces = rng.normal(size=(6, 3)) * 1e5
    _, base = model.step_packed(state, h, pts, forces, ground)
    g = model.packed_rail_compliance(h, pts)
    assert g.shape == (48, 18)
    eps = 1e3
    for col in range(18):
        f = forces.copy()
        f.flat[col] += eps
        _, moved = model.step_packed(state, h, pts, f, ground)
        if not pts.active[col // 3]:
            np.testing.assert_array_equal(moved, base)  # an inactive point takes no load
            np.testing.assert_array_equal(g[:, col], 0.0)
            continue
        np.testing.assert_allclose(g[:, col], (moved - base).ravel() / eps, rtol=0,
                                   atol=1e-7 * np.abs(g).max())
    np.testing.assert_array_equal(g.reshape(6, 8, 18)[~pts.active], 0.0)


def test_packed_compliance_does_not_depend_on_the_inactive_points(full):
    """The active points' block is that of the same points alone, bit for bit (the sums run
    over the same terms in the same order), wherever the inactive ones lie."""
    rng = np.random.default_rng(12)
    pts = _points_with_inactive(rng, 7, inactive=[0, 3, 6])
    on = pts.active
    alone = ContactPoints(pts.track[on], pts.s[on], pts.v[on], pts.y[on], pts.active[on])
    g = full.packed_rail_compliance(0.005, pts).reshape(7, 8, 7, 3)
    g_alone = full.packed_rail_compliance(0.005, alone).reshape(4, 8, 4, 3)
    np.testing.assert_array_equal(g[np.ix_(on, np.arange(8), on, np.arange(3))], g_alone)


def test_operator_compliance_is_the_sparse_products_bit_for_bit(full):
    """The compiled sums equal the products they replace, ``B_b[rows]·(K⁻¹·B_0[rows]ᵀ)``
    with K⁻¹·B_0ᵀ from ``sparse_load_response``, bit for bit; points at both ends of the
    deck among them (the first and last dofs)."""
    rng = np.random.default_rng(13)
    some = _points_with_inactive(rng, 5, inactive=[2])
    length = BridgeParameters.paper().length
    pts = ContactPoints(np.r_[some.track, 1, 2], np.r_[some.s, 0.2, length - 0.2],
                        np.r_[some.v, 30.0, 30.0], np.r_[some.y, 0.75, -0.75],
                        np.r_[some.active, True, True])
    h = 0.005
    op = full._operator(pts)
    rows = np.flatnonzero(np.repeat(pts.active, 3))
    blocks = [op.n0, op.d1, op.d2]
    response = full._integrator.sparse_load_response(h, blocks[0][rows].T)
    expected = np.stack([b[rows] @ response for b in blocks])
    found = full._integrator.operator_compliance(h, op.indptr, op.indices, op.data, rows)
    assert np.abs(expected).max() > 0
    np.testing.assert_array_equal(found, expected)


def test_operator_compliance_by_solves_beyond_the_dense_limit(full, monkeypatch):
    """A model above :data:`DENSE_INVERSE_LIMIT` takes solves instead of the inverse: the
    same compliance to round-off (1e-10 of the largest entry)."""
    rng = np.random.default_rng(14)
    pts = _points_with_inactive(rng, 4, inactive=[1])
    h = 0.005
    op = full._operator(pts)
    rows = np.flatnonzero(np.repeat(pts.active, 3))
    dense = full._integrator.operator_compliance(h, op.indptr, op.indices, op.data, rows)
    monkeypatch.setattr(newmark, "DENSE_INVERSE_LIMIT", 10)
    solved = full._integrator.operator_compliance(h, op.indptr, op.indices, op.data, rows)
    np.testing.assert_allclose(solved, dense, rtol=0, atol=1e-10 * np.abs(dense).max())
