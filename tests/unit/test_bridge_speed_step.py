"""The bridge step's reuse of its force-independent terms against the uncached formulas.

A coupled macro step evaluates the bridge several times from one start state with new
forces; :class:`bridge_fmu.newmark.FullIntegrator` keeps M·pm, C·pc and the state terms of
the update for the last (read-only) start state and step size, and the rail products are
compiled. Each of these evaluates the same floating-point operations in the same order as
the formulas they replace, which this file keeps as the reference (the implementation
before the change): the results must be equal bit for bit, so every comparison is
``assert_array_equal``, through repeated iterations with different forces, a change of step
size, a new state, and arrays changed in place (never taken from the cache).
"""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.cosim_bridge_slave import CosimBridge
from bridge_fmu.model import BridgeModel, BridgeState, BridgeStepError
from bridge_fmu.newmark import FullIntegrator, NewmarkCoefficients
from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import ContactPoints, RailKinematics

H = 2e-3


@pytest.fixture(scope="module")
def model() -> BridgeModel:
    return BridgeModel(BridgeParameters.paper())


def _reference_integrator_step(integrator: FullIntegrator, u, v, a, force, h):
    """The full Newmark step as written before the terms were kept (with the integrator's
    linear solve, ``solver(h)``, itself checked against SuperLU in
    ``test_bridge_speed_solve.py``)."""
    c = NewmarkCoefficients(h)
    pm, pc = c.predictors(u, v, a)
    rhs = force + integrator.mass @ pm + integrator.damping @ pc
    u1 = integrator.solver(h).solve(rhs)
    v1, a1 = c.update(u, v, a, u1)
    return u1, v1, a1


def _reference_rail_kinematics(op, points, q, qdot, qddot) -> RailKinematics:
    """Rail motion as written before the compiled product: one SciPy product with the
    stacked operator, then the convective terms; the rail's velocity along the track (x_T
    of N·q̇) and its yaw (y_T of N'·q)."""
    vel = np.repeat(points.v, 3)
    n_rows = op.n0.shape[0]
    prod = op.stacked @ np.column_stack([q, qdot, qddot])
    n0, d1, d2 = prod[:n_rows], prod[n_rows:2 * n_rows], prod[2 * n_rows:]
    u = n0[:, 0]
    v = n0[:, 1] + vel * d1[:, 0]
    a = n0[:, 2] + 2 * vel * d1[:, 1] + vel**2 * d2[:, 0]
    return RailKinematics(*(x.reshape(-1, 3)[:, 1:] for x in (u, v, a)),
                          n0[:, 1].reshape(-1, 3)[:, 0], d1[:, 0].reshape(-1, 3)[:, 1])


def _reference_model_step(model: BridgeModel, state: BridgeState, h, points, forces, acc):
    """BridgeModel.step (full integrator) as written before: load through the SciPy
    transpose, the uncached Newmark step, the rail motion through SciPy."""
    op = model.rail_operator(points)
    masked = np.where(points.active[:, None], forces, 0.0)
    load = np.zeros(model.n_dofs) + op.n0.T @ masked.ravel()
    load = load + model.ground_load(acc)  # x + (−y) is x − y in IEEE arithmetic
    u, v, a = _reference_integrator_step(model._integrator, state.u, state.v, state.a, load, h)
    return BridgeState(state.t + h, u, v, a), _reference_rail_kinematics(op, points, u, v, a)


def _points(n: int, shift: float, rng) -> ContactPoints:
    track = rng.integers(1, 3, n)
    s = np.sort(rng.uniform(3.0, 190.0, n)) + shift
    y = np.where(np.arange(n) % 2 == 0, 0.75, -0.75)
    active = np.ones(n, dtype=bool)
    active[[2, 7]] = False  # inactive slots: no load, zero motion
    return ContactPoints(track, s, rng.uniform(20.0, 40.0, n), y, active)


def _forces(n: int, rng) -> np.ndarray:
    return np.column_stack([rng.normal(0, 1e3, n), rng.normal(2e3, 5e2, n),
                            rng.normal(-7e4, 5e3, n)])


def _assert_states_equal(got: BridgeState, want: BridgeState) -> None:
    for name in ("u", "v", "a"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))


def _assert_rails_equal(got: RailKinematics, want: RailKinematics) -> None:
    for name in ("u", "v", "a", "vx", "yaw"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))


def test_integrator_iterations_from_one_state_equal_the_uncached_step(model):
    """Three iterations from one read-only state with different forces, then a change of
    step size from the same state, then a step from the new state: each equals the
    uncached step bit for bit, and the kept terms are those of the current start."""
    integ = model._integrator
    rng = np.random.default_rng(21)
    n = model.n_dofs
    state = [rng.normal(0, s, n) for s in (1e-3, 1e-2, 1e-1)]
    for x in state:
        x.flags.writeable = False
    for h in (H, H, H, 0.5 * H):
        for _ in range(3):
            force = rng.normal(0, 1e5, n)
            got = integ.step(*state, force, h)
            want = _reference_integrator_step(integ, *state, force, h)
            for g, w in zip(got, want, strict=True):
                np.testing.assert_array_equal(g, w)
        assert integ._start.starts(*state, h)
    new = list(got)
    for x in new:
        x.flags.writeable = False
    force = rng.normal(0, 1e5, n)
    got = integ.step(*new, force, H)
    for g, w in zip(got, _reference_integrator_step(integ, *new, force, H), strict=True):
        np.testing.assert_array_equal(g, w)
    assert integ._start.starts(*new, H)


@pytest.mark.parametrize("kind", ["writeable", "read-only view"])
def test_changeable_state_arrays_are_never_taken_from_the_cache(model, kind):
    """Arrays that can be changed in place (writeable ones, read-only views of writeable
    data) are not a key: after an in-place change the step is that of the changed values
    (a stale M·pm would differ by 1e-3 relative)."""
    integ = model._integrator
    rng = np.random.default_rng(22)
    data = [rng.normal(0, 1e-3, model.n_dofs) for _ in range(3)]
    state = data if kind == "writeable" else [x.view() for x in data]
    for x in state:
        x.flags.writeable = kind == "writeable"
    force = rng.normal(0, 1e5, model.n_dofs)
    first = integ.step(*state, force, H)
    data[0] *= 1.001
    got = integ.step(*state, force, H)
    want = _reference_integrator_step(integ, *state, force, H)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    assert not np.array_equal(got[0], first[0])


def test_model_steps_equal_the_previous_implementation(model):
    """Coupled-step pattern of the model: per macro step new points (one track and two,
    inactive slots), three iterations from the same state with new forces and ground
    acceleration, a macro step of a different size; states and rail motion bit for bit
    equal to the previous formulation, states read-only."""
    rng = np.random.default_rng(23)
    n = 24
    state = ref = model.initial_state()
    for k, h in enumerate((H, H, 1.5 * H, H)):
        points = _points(n, 0.06 * k, rng)
        for _ in range(3):
            forces, acc = _forces(n, rng), rng.normal(0, 1.0, 3)
            new, rail = model.step(state, h, points, forces, acc)
            want, want_rail = _reference_model_step(model, ref, h, points, forces, acc)
            _assert_states_equal(new, want)
            _assert_rails_equal(rail, want_rail)
        assert not any(x.flags.writeable or x.base is not None for x in (new.u, new.v, new.a))
        state, ref = new, want


def test_slave_iterations_with_rollback_equal_the_previous_formulation():
    """The bridge slave driven as by an implicit master (state saved, three iterations
    with new forces, restored between them): rail outputs and deck-midpoint monitors equal
    the previous model step and ``deck_displacement`` of u and a, bit for bit."""
    n = 16
    slave = CosimBridge(instance_name="b", n_contacts=n)
    slave.exit_initialization_mode()
    model = slave._model
    rng = np.random.default_rng(24)
    ref = model.initial_state()
    sigma = np.array([model.midpoint_sigma])
    active = np.ones(n, dtype=bool)
    active[5] = False
    slave._active[:] = active
    slave._track[:] = rng.integers(1, 3, n)
    for k in range(3):
        s = np.sort(rng.uniform(3.0, 190.0, n))
        v = rng.uniform(20.0, 40.0, n)
        y = np.where(np.arange(n) % 2 == 0, 0.75, -0.75)
        points = ContactPoints(np.where(active, slave._track, 1), np.where(active, s, 0.0), v,
                               y, active)
        saved = slave._get_fmu_state()
        for it in range(3):
            if it:
                slave._set_fmu_state(saved)
            forces, acc = _forces(n, rng), rng.normal(0, 1.0, 3)
            slave._inputs[:] = np.column_stack([s, v, y, forces])
            slave._ground[:] = acc
            assert slave.do_step(k * H, H)
            want, rail = _reference_model_step(model, ref, H, points, forces, acc)
            for c, x in enumerate((rail.u, rail.v, rail.a)):
                np.testing.assert_array_equal(slave._rail[:, 2 * c:2 * c + 2],
                                              np.where(active[:, None], x, 0.0))
            u = model.deck_displacement(want.u, sigma)[0]
            a = model.deck_displacement(want.a, sigma)[0]
            np.testing.assert_array_equal(slave._monitor, [u[2], u[1], a[2], a[1]])
        ref = want


def test_model_step_without_forces_or_with_a_repeated_acceleration(model):
    """``forces=None`` loads nothing (the step with zero forces, bit for bit); a ground
    acceleration equal to the last one, in another array, gives the step of a fresh model;
    one of another shape is refused."""
    rng = np.random.default_rng(4)
    points, state = _points(12, 0.0, rng), model.initial_state()
    acc = rng.normal(0, 1.0, 3)
    none, rail_none = model.step(state, H, points, None, acc)
    zero, rail_zero = model.step(state, H, points, np.zeros((12, 3)), acc.copy())
    _assert_states_equal(none, zero)
    _assert_rails_equal(rail_none, rail_zero)
    fresh = BridgeModel(BridgeParameters.paper()).step(state, H, points, np.zeros((12, 3)),
                                                       acc)
    _assert_states_equal(zero, fresh[0])
    with pytest.raises(ValueError, match="shape"):
        model.step(state, H, points, np.zeros((12, 3)), np.zeros((1, 3)))


def test_packed_steps_equal_the_previous_formulation_packed(model):
    """``step_packed`` (the monolithic solver's step) gives the state of the previous
    formulation and its rail motion packed (n, 8), zero at the inactive points, bit for bit,
    with and without a ground acceleration; the modal integrator's (its own path) equals its
    ``step`` packed. Inactive points carry no load: NaN forces there change nothing."""
    rng = np.random.default_rng(25)
    n = 20
    state = ref = model.initial_state()
    for k, acc in enumerate((rng.normal(0, 1.0, 3), None, rng.normal(0, 1.0, 3))):
        points = _points(n, 0.05 * k, rng)
        forces = _forces(n, rng)
        want, rail = _reference_model_step(model, ref, H, points, forces,
                                           np.zeros(3) if acc is None else acc)
        forces[~points.active] = np.nan
        got, packed = model.step_packed(state, H, points, forces, acc)
        _assert_states_equal(got, want)
        np.testing.assert_array_equal(
            packed, np.where(points.active[:, None], rail.packed(), 0.0), strict=True)
        assert not packed[~points.active].any()
        state, ref = got, want
    modal = BridgeModel(BridgeParameters.paper(), integrator="modal", n_modes=12)
    state = modal.initial_state()
    points, forces, acc = _points(n, 0.0, rng), _forces(n, rng), rng.normal(0, 1.0, 3)
    want, rail = modal.step(state, H, points, forces, acc)
    got, packed = modal.step_packed(state, H, points, forces, acc)
    _assert_states_equal(got, want)
    np.testing.assert_array_equal(packed, np.where(points.active[:, None], rail.packed(), 0.0))


def test_a_prepared_step_gives_step_packed_for_every_force(model):
    """``prepare_step(...).run(forces)`` (the contact solve's iterates of one step) gives
    ``step_packed``'s state and packed rail motion bit for bit, for several forces in turn
    from one preparation, with and without a ground acceleration; it refuses forces of
    another shape and names non-finite loads; there is none for the modal integrator or
    without points (their steps are ``step_packed``'s own)."""
    rng = np.random.default_rng(29)
    n = 16
    state = model.initial_state()
    for k, acc in enumerate((rng.normal(0, 1.0, 3), None)):
        points = _points(n, 0.07 * k, rng)
        prepared = model.prepare_step(state, H, points, acc, t_end=0.002)
        for _ in range(3):
            forces = _forces(n, rng)
            want, want_packed = model.step_packed(state, H, points, forces, acc, t_end=0.002)
            got, _, packed = prepared.run(forces)
            _assert_states_equal(got, want)
            np.testing.assert_array_equal(packed, want_packed, strict=True)
        state = got
    with pytest.raises(ValueError, match=r"forces must have shape \(16, 3\)"):
        prepared.run(np.zeros((15, 3)))
    bad = _forces(n, rng)
    bad[np.flatnonzero(points.active)[0], 1] = np.inf
    with pytest.raises(BridgeStepError, match="non-finite loads"):
        prepared.run(bad)
    with pytest.raises(ValueError, match="step size must be positive"):
        model.prepare_step(state, 0.0, points, None)
    modal = BridgeModel(BridgeParameters.paper(), integrator="modal", n_modes=12)
    assert modal.prepare_step(modal.initial_state(), H, points, None) is None
    none = ContactPoints(np.ones(0, dtype=int), np.zeros(0), np.zeros(0), np.zeros(0),
                         np.zeros(0, dtype=bool))
    assert model.prepare_step(state, H, none, None) is None


def test_non_finite_results_of_the_compiled_step_are_named(model):
    """The compiled step checks what the step of NumPy operations checked, in its order:
    a NaN force on an active point (the loads), a start velocity so large that the
    right-hand side overflows (the displacements), a NaN point speed, on an active point or
    an inactive one (the rail motion); each a BridgeStepError naming the end time, for
    ``step`` and ``step_packed`` alike."""
    rng = np.random.default_rng(26)
    points = _points(10, 0.0, rng)
    state = model.initial_state()
    fast = BridgeState(state.t, state.u, np.full(model.n_dofs, 1e308), state.a)
    bad_force = _forces(10, rng)
    bad_force[4, 2] = np.nan
    cases = [(state, points, bad_force, "loads"),
             (fast, points, _forces(10, rng), "displacements")]
    for slot in (3, 2):  # active, inactive
        assert points.active[slot] == (slot == 3)
        speed = np.where(np.arange(10) == slot, np.nan, points.v)
        slow = ContactPoints(points.track, points.s, speed, points.y, points.active)
        cases.append((state, slow, _forces(10, rng), "rail motion"))
    for start, pts, forces, what in cases:
        for step in (model.step, model.step_packed):
            with pytest.raises(BridgeStepError, match=rf"t = 0\.002 s gave non-finite {what}"):
                step(start, H, pts, forces, np.zeros(3))


def test_states_of_the_wrong_length_are_refused(model):
    """A state whose arrays are not of the model's dofs is a ValueError (the compiled step
    does not check its indices), for ``step``, ``step_packed`` and the step's terms."""
    rng = np.random.default_rng(27)
    points, forces = _points(10, 0.0, rng), _forces(10, rng)
    n = model.n_dofs
    for u, v, a in ((n - 1, n, n), (n, n + 5, n), (n, n, n - 200)):
        state = BridgeState(0.0, np.zeros(u), np.zeros(v), np.zeros(a))
        for step in (model.step, model.step_packed):
            with pytest.raises(ValueError, match=rf"must have shape \({n},\)"):
                step(state, H, points, forces, np.zeros(3))
        with pytest.raises(ValueError, match="must have shape"):
            model._integrator.step_start(state.u, state.v, state.a, H)


def test_one_compiled_version_serves_every_caller(model):
    """Writeable and read-only states, forces, speeds and flags (a caller's arrays, the
    frozen states, read-only views) and a step size of another float type all run the one
    compiled step and the one compiled start of a step (no compilation at run time)."""
    from bridge_fmu import newmark, step_kernel

    rng = np.random.default_rng(28)
    points, forces = _points(12, 0.0, rng), _forces(12, rng)
    frozen = model.initial_state()
    writeable = BridgeState(0.0, *(np.zeros(model.n_dofs) for _ in range(3)))

    def read_only(x):
        x = x.copy()
        x.flags.writeable = False
        return x

    locked = ContactPoints.trusted(points.track, points.s, read_only(points.v), points.y,
                                   read_only(points.active))
    for state in (frozen, writeable):
        for pts, f in ((points, forces), (locked, read_only(forces))):
            for h in (H, np.float32(H)):
                model.step_packed(state, h, pts, f, np.zeros(3))
                model.step(state, h, pts, f, None)
    assert len(step_kernel.full_step.signatures) == 1
    assert len(newmark._step_terms.signatures) == 1


def test_a_repeated_step_reuses_its_preparation(model):
    """A coupled step's iterations (the same frozen start state, equal points in new
    objects, the same ground acceleration, step size and end time) reuse the last prepared
    step; another state, ground acceleration or point set prepares anew; a writeable state
    is never taken as the same. The results stay those of ``step_packed``."""
    rng = np.random.default_rng(30)
    points = _points(12, 0.0, rng)
    state, acc = model.initial_state(), rng.normal(0, 1.0, 3)

    def again(p):
        return ContactPoints(p.track.copy(), p.s.copy(), p.v.copy(), p.y.copy(),
                             p.active.copy())

    first = model._prepared(state, H, points, acc, 0.002)
    assert model._prepared(state, H, again(points), acc.copy(), 0.002) is first
    assert model._prepared(state, H, points, acc + 1e-3, 0.002) is not first
    moved = again(points)
    moved.s[0] += 1e-3
    assert model._prepared(state, H, moved, acc, 0.002) is not model._prepared(
        state, H, points, acc, 0.002)
    end, _, _ = first.run(_forces(12, rng))
    assert model._prepared(end, H, points, acc, 0.004) is not first
    other, _, _ = model._prepared(state, H, points, acc, 0.002).run(_forces(12, rng))
    twin = BridgeState(end.t, end.u, end.v, end.a)  # another object, the same arrays
    again_end = model._prepared(end, H, points, acc, 0.004)
    assert model._prepared(other, H, points, acc, 0.004) is not again_end  # other values
    assert model._prepared(twin, H, points, acc, 0.004) is not again_end  # another state
    forces = _forces(12, rng)
    for start in (end, other):  # each from its own start terms
        want = model.step_packed(start, H, points, forces, acc, t_end=0.004)
        got = model._prepared(start, H, again(points), acc, 0.004).run(forces)
        _assert_states_equal(got[0], want[0])
        np.testing.assert_array_equal(got[2], want[1], strict=True)
    flags = points.active.copy()
    kept = model._prepared(end, H, ContactPoints(points.track, points.s, points.v, points.y,
                                                 flags), acc, 0.006)
    flags[:] = False  # the caller's buffer changed after the preparation
    assert kept._active.any()
    writeable = BridgeState(0.0, *(np.zeros(model.n_dofs) for _ in range(3)))
    kept = model._prepared(writeable, H, points, acc, 0.002)
    assert model._prepared(writeable, H, points, acc, 0.002) is not kept
    forces = _forces(12, rng)
    for start in (state, writeable):
        want = model.step_packed(start, H, points, forces, acc, t_end=0.002)
        got = model.step_packed(start, H, again(points), forces, acc, t_end=0.002)
        _assert_states_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1], strict=True)
