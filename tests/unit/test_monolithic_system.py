"""The monolithic solver's pieces against independent calculations with the physics classes:
the condensed bridge step, the converged contact solve, the rigid-track limit, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ConfigurationError, ConvergenceError
from cosim.master.coupling import gauss_seidel_order
from cosim.monolithic import MonolithicSystem
from cosim.monolithic.compliance import condense_bridge
from cosim.monolithic.sensitivity import RAIL_COMPONENTS, pack_rail, unpack_rail
from cosim.monolithic.train_setup import TrainOnBridge, no_ground_motion, train_connections

H = 5e-3


def _shake(t: float) -> np.ndarray:
    """A smooth made-up ground acceleration (east, north, up) [m/s²]."""
    return np.array([1.2 * np.sin(9.0 * t), -0.8 * np.cos(14.0 * t), 0.5 * np.sin(30.0 * t)])


@pytest.fixture(scope="module")
def system() -> MonolithicSystem:
    """Two vehicles on the curved paper bridge (front 40 m onto the deck: vehicle 2 partly on
    the approach), under ground motion."""
    return TrainOnBridge(s_front0=40.0, ground_acc=_shake).monolithic()


def test_condensed_bridge_step_is_exact(system):
    """The bridge step is linear in the forces: r_free + G·F equals the rail motion of a
    bridge step with the forces F (random, 100 kN scale, at the active points) to round-off
    (1e-9 of the largest value), from a deformed moving state."""
    bridge = system.bridge
    state = system.initial_state()
    for _ in range(3):
        state, _ = system.step(state, H)
    wheels = system.contacts.at(state.t + H)
    points = wheels.points
    assert 0 < points.active.sum() < len(points)
    points = type(points)(points.track, np.where(points.active, points.s, 0.0), points.v,
                          points.y, points.active)
    acc = _shake(state.t + H)
    condensed = condense_bridge(bridge, state.bridge, H, points, acc, state.t + H)
    forces = np.random.default_rng(3).normal(0.0, 1e5, (len(points), 3))
    forces[~points.active] = 0.0
    _, rail = bridge.step(state.bridge, H, points, forces, acc)
    expected = np.where(points.active[:, None], pack_rail(rail), 0.0)
    got = condensed.rail(forces)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def test_converged_step_satisfies_bridge_and_vehicles(system):
    """After a step, the forces and rail motions satisfy each subsystem: every vehicle step
    with the reported rail motion gives the reported forces (to the tolerance, 1e-10 of the
    static wheel load, times 10 for the vehicles' own convergence), and the bridge step with
    the reported forces gives the reported rail motion and the state's bridge (to G·ΔF: ≤
    1e-9 of their peaks)."""
    state = system.initial_state()
    for _ in range(4):
        previous = state
        state, out = system.step(state, H)
    assert out.residual <= system.tolerance
    scale = system.force_scale
    for m, (vehicle, v_out) in enumerate(zip(system.vehicles, out.vehicles, strict=True)):
        _, wheel = vehicle.step(previous.vehicles[m], H, v_out.rail, _shake(out.t))
        np.testing.assert_allclose(wheel.force, v_out.forces.force, rtol=0,
                                   atol=10 * system.tolerance * scale)
    points = system.contacts.at(out.t).points
    forces = np.concatenate([v.forces.force for v in out.vehicles])
    active = points.active
    bridge_points = type(points)(points.track, np.where(active, points.s, 0.0), points.v,
                                 points.y, active)
    bridge_end, rail = system.bridge.step(previous.bridge, H, bridge_points,
                                          np.where(active[:, None], forces, 0.0), _shake(out.t))
    reported = np.concatenate([pack_rail(v.rail) for v in out.vehicles])
    expected = np.where(active[:, None], pack_rail(rail), 0.0)
    peak = np.abs(expected).max(axis=0)
    assert np.all(np.abs(reported - expected).max(axis=0) <= 1e-9 * peak)
    # the state's bridge is the bridge step under the reported forces (to G·ΔF)
    u_peak = np.abs(bridge_end.u).max()
    assert np.abs(state.bridge.u - bridge_end.u).max() <= 1e-9 * u_peak


def test_without_bridge_every_vehicle_runs_on_rigid_track():
    """With no bridge the solver steps each vehicle on rigid rails: bitwise the vehicle's own
    step with zero rail motion, one iteration, zero residual."""
    case = TrainOnBridge(n_vehicles=1, ground_acc=_shake)
    params = case.bridge_parameters()
    vehicles, _ = case.vehicle_models(params)
    system = MonolithicSystem(None, vehicles, _shake)
    state = system.initial_state()
    alone = vehicles[0].equilibrium_state()
    for _ in range(3):
        state, out = system.step(state, H)
        alone, wheel = vehicles[0].step(alone, H, unpack_rail(np.zeros((8, RAIL_COMPONENTS))),
                                        _shake(state.t))
        assert (out.iterations, out.residual) == (1, 0.0)
    np.testing.assert_array_equal(state.vehicles[0].q, alone.q)
    np.testing.assert_array_equal(out.vehicles[0].forces.force, wheel.force)
    assert not out.vehicles[0].points.active.any()


def test_a_vehicle_off_the_bridge_steps_once_per_step(monkeypatch):
    """Vehicle 2 of a train entering the bridge stays on the approach for the first steps:
    its rail motion is zero whatever the forces, so the contact solve steps it once per
    macro step (vehicle 1, on the deck, once per iteration), and its trajectory is bitwise
    that of the vehicle alone on rigid track. (Counted through the vehicles' own step, which
    the counting wrapper makes the solver call one by one; the batched calls keep the same
    rule, ``tests/unit/test_monolithic_batch.py``.)"""
    case = TrainOnBridge(s_front0=20.0, ground_acc=_shake)
    system = case.monolithic()
    calls = {id(v): 0 for v in system.vehicles}
    step = type(system.vehicles[0]).step

    def counted(vehicle, *args, **kwargs):
        calls[id(vehicle)] += 1
        return step(vehicle, *args, **kwargs)

    state = system.initial_state()
    alone = system.vehicles[1].equilibrium_state()
    monkeypatch.setattr(type(system.vehicles[0]), "step", counted)
    iterations = 0
    for _ in range(4):
        state, out = system.step(state, H)
        assert out.vehicles[0].points.active.any() and not out.vehicles[1].points.active.any()
        iterations += out.iterations
        rigid = unpack_rail(np.zeros((8, RAIL_COMPONENTS)))
        alone, wheel = step(system.vehicles[1], alone, H, rigid, _shake(state.t))
    assert iterations > 4
    assert calls[id(system.vehicles[1])] == 4
    assert calls[id(system.vehicles[0])] >= iterations
    np.testing.assert_array_equal(state.vehicles[1].q, alone.q)
    np.testing.assert_array_equal(out.vehicles[1].forces.force, wheel.force)


def test_time_stays_on_the_integer_grid(system):
    """t_k = k·h exactly after many steps (no accumulation of h)."""
    state = system.initial_state()
    for _ in range(7):
        state, out = system.step(state, 0.1 / 7)
    assert state.t == out.t == 7 * (0.1 / 7)


def test_too_few_iterations_raise_a_convergence_error():
    """One Newton iteration cannot meet 1e-10 with wheels on the bridge: ConvergenceError
    naming the step."""
    system = TrainOnBridge(n_vehicles=1, ground_acc=no_ground_motion).monolithic(
        max_iterations=1)
    with pytest.raises(ConvergenceError, match="step 1"):
        system.step(system.initial_state(), H)


def test_a_convergence_error_after_a_change_of_step_names_the_step_of_the_new_grid():
    """After two steps of H a step of H/2 is step 1 of its own grid t0 + k·h (the state's
    k), at t = 2H + H/2: the error names that step and time (not step 3)."""
    case = TrainOnBridge(n_vehicles=1, ground_acc=no_ground_motion)
    state = case.monolithic().initial_state()
    steady = case.monolithic()
    for _ in range(2):
        state, _ = steady.step(state, H)
    strict = case.monolithic(max_iterations=1)
    with pytest.raises(ConvergenceError, match=r"at step 1 \(t = ") as info:
        strict.step(state, H / 2)
    assert info.value.time == pytest.approx(2.5 * H, rel=1e-12)


def test_the_co_simulation_steps_vehicles_then_the_bridge():
    """The in-process and FMU systems declare ground, vehicles, bridge, so a Gauss–Seidel
    scheme without an order of its own (the comparison's, the benchmark's) steps them in
    the study's order: each vehicle with the rail motion of the last iterate, the bridge
    with the vehicles' fresh forces."""
    for n in (1, 3):
        system = TrainOnBridge(n_vehicles=n, ground_acc=no_ground_motion).coupled_system()
        names = [s.name for s in system.subsystems]
        order = gauss_seidel_order(names, train_connections(n))
        assert order == ["ground", *(f"veh{m}" for m in range(1, n + 1)), "bridge"]


def test_bad_settings_are_reported_together():
    """Non-positive tolerance and zero iterations: one ConfigurationError listing both."""
    with pytest.raises(ConfigurationError) as err:
        MonolithicSystem(None, [], no_ground_motion, tolerance=0.0, max_iterations=0)
    assert len(err.value.problems) == 3


def test_bridge_spans_without_a_bridge_are_refused():
    """Spans name where the bridge lies; without one no wheel may be reported on it (the
    spans were taken, and wheels inside them reported ``active``)."""
    case = TrainOnBridge(n_vehicles=1, ground_acc=no_ground_motion)
    vehicles, _ = case.vehicle_models(case.bridge_parameters())
    with pytest.raises(ConfigurationError, match="bridge_spans given without a bridge"):
        MonolithicSystem(None, vehicles, no_ground_motion, bridge_spans=[(0.0, 100.0)])
