"""The monolithic contact solve with a kept Newton matrix, against independent calculations.

The solver evaluates every iterate by the bridge step itself and keeps the bridge compliance
G and the factors of ``I − D·G`` across steps (rebuilt when wheels come onto the bridge, when
h changes or when the iteration slows). Over a run in which a wheelset enters the deck and
the step size changes, each converged step is checked against the subsystems' own steps, and
against a separate solve of the exactly condensed system ``F = F_v(r_free + G·F)``.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from cosim.monolithic.compliance import (
    NewtonMatrix,
    RailCompliance,
    condense_bridge,
    rail_compliance,
)
from cosim.monolithic.sensitivity import (
    RAIL_COMPONENTS,
    VehicleSensitivity,
    pack_rail,
    rail_sensitivity,
    unpack_rail,
)
from cosim.monolithic.train_setup import TrainOnBridge

STEPS = (5e-3,) * 16 + (2.5e-3,) * 4
"""Sixteen 5 ms steps (the second wheelset, 1.75 m before the bridge at t = 0, comes onto
it at 0.0525 s), then four of 2.5 ms (a change of h)."""


def _shake(t: float) -> np.ndarray:
    """A smooth made-up ground acceleration (east, north, up) [m/s²]."""
    return np.array([1.2 * np.sin(9.0 * t), -0.8 * np.cos(14.0 * t), 0.5 * np.sin(30.0 * t)])


@pytest.fixture(scope="module")
def run():
    """Two vehicles on the curved paper bridge, the first wheelset on the deck at t = 0;
    per step (state before, state after, outputs)."""
    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic()
    state = system.initial_state()
    history = []
    for h in STEPS:
        new, out = system.step(state, h)
        history.append((state, new, out))
        state = new
    return system, history


def _bridge_points(points):
    """Inactive slots parked at s = 0 (as the bridge FMU treats them)."""
    on = points.active
    return type(points)(points.track, np.where(on, points.s, 0.0), points.v, points.y, on)


def test_the_run_exercises_kept_and_rebuilt_matrices(run):
    """The run covers what the kept matrix must survive: the active wheels change, h
    changes (the compliance is rebuilt at that step), and some steps reuse a compliance of
    an earlier step's points (no build)."""
    _, history = run
    active = [out.vehicles[0].points.active.sum() for _, _, out in history]
    assert len(set(active)) > 1
    change = STEPS.index(2.5e-3)
    assert history[change][2].compliance_updates >= 1
    assert any(out.compliance_updates == 0 for _, _, out in history[1:])


def test_each_step_satisfies_the_bridge_and_every_vehicle_step(run):
    """Each converged step's reported rail motions and forces satisfy the subsystems:

    - every vehicle step under the reported rail motion gives the reported forces (to the
      tolerance, 1e-10 of the largest static wheel load, times 10 for the vehicle step's own
      convergence);
    - the bridge step with the reported forces gives the reported rail motion to
      ``‖G‖∞·tolerance·load`` (the reported forces are the vehicles', the rail motion the
      bridge's under the last iterate, which differ by at most the residual; G the exact
      compliance of that step, plus 1e-12 of the peak for round-off), and the reported
      bridge state to 1e-8 of its peak displacement (that residual is 1e-10 of a wheel
      load; the deck's deflection under all wheels is ≥ 1e6 times it).
    """
    system, history = run
    scale, tol = system.force_scale, system.tolerance
    for h, (before, after, out) in zip(STEPS, history, strict=True):
        assert out.residual <= tol
        for m, (vehicle, v_out) in enumerate(zip(system.vehicles, out.vehicles, strict=True)):
            _, wheel = vehicle.step(before.vehicles[m], h, v_out.rail, _shake(out.t))
            np.testing.assert_allclose(wheel.force, v_out.forces.force, rtol=0,
                                       atol=10 * tol * scale)
        points = _bridge_points(system.contacts.at(out.t).points)
        forces = np.concatenate([v.forces.force for v in out.vehicles])
        loads = np.where(points.active[:, None], forces, 0.0)
        bridge, rail = system.bridge.step(before.bridge, h, points, loads, _shake(out.t))
        expected = np.where(points.active[:, None], pack_rail(rail), 0.0)
        reported = np.concatenate([pack_rail(v.rail) for v in out.vehicles])
        g = rail_compliance(system.bridge, before.bridge, h, points).matrix
        bound = (np.abs(g).sum(axis=1).reshape(-1, RAIL_COMPONENTS) * tol * scale
                 + 1e-12 * np.abs(expected).max(axis=0))
        assert np.all(np.abs(reported - expected) <= bound)
        np.testing.assert_allclose(after.bridge.u, bridge.u, rtol=0,
                                   atol=1e-8 * np.abs(bridge.u).max())
        assert after.bridge is out.bridge


def _condensed_solve(system, state, h, tolerance):
    """The step's contact forces by Newton's method on the exactly condensed bridge,
    ``F = F_v(r_free + G·F)``, with D by differences at the start of the step: forces (n, 3)
    of the wheels on the bridge (zeros elsewhere) and ``I − D·G`` on them."""
    t1 = state.t + h
    acc = _shake(t1)
    points = _bridge_points(system.contacts.at(t1).points)
    on = points.active
    condensed = condense_bridge(system.bridge, state.bridge, h, points, acc, t1)
    rows = np.flatnonzero(np.repeat(on, 3))

    def vehicle_forces(forces):
        rails = condensed.rail(forces)
        return rails, np.concatenate([
            v.step(state.vehicles[m], h, unpack_rail(rails[sl]), acc)[1].force
            for m, (v, sl) in enumerate(zip(system.vehicles, system.contacts.slots,
                                            strict=True))])

    forces = np.where(on[:, None], state.forces, 0.0)
    rails, f_v = vehicle_forces(forces)
    d = np.zeros((3 * len(on), RAIL_COMPONENTS * len(on)))
    for m, (v, sl) in enumerate(zip(system.vehicles, system.contacts.slots, strict=True)):
        r = RAIL_COMPONENTS
        d[3 * sl.start:3 * sl.stop, r * sl.start:r * sl.stop] = rail_sensitivity(
            v, state.vehicles[m], h, rails[sl], acc, on[sl])
    jacobian = (np.eye(3 * len(on)) - d @ condensed.compliance)[np.ix_(rows, rows)]
    for _ in range(30):
        r = (forces - f_v).ravel()[rows]
        if np.abs(r).max() <= tolerance * system.force_scale:
            return np.where(on[:, None], f_v, 0.0), jacobian
        flat = forces.ravel().copy()
        flat[rows] -= np.linalg.solve(jacobian, r)
        forces = flat.reshape(forces.shape)
        rails, f_v = vehicle_forces(forces)
    raise AssertionError("the condensed reference solve did not converge")


@pytest.mark.parametrize("index", [1, STEPS.index(2.5e-3) - 6, STEPS.index(2.5e-3),
                                   len(STEPS) - 1])
def test_agrees_with_the_exactly_condensed_solve(run, index):
    """From the same start state, the solver's forces equal those of a Newton solve of the
    exactly condensed system (``condense_bridge``, fresh D, converged to 1e-12 of the static
    wheel load) to what the two residuals allow: ``‖(I − D·G)⁻¹‖∞·(tol + 1e-12)·load``,
    times 2 for the difference quotients of D. Steps: one with a kept compliance, the one
    where the second wheelset has entered, the change of h and the last one."""
    system, history = run
    before, _, out = history[index]
    h = STEPS[index]
    expected, jacobian = _condensed_solve(system, before, h, 1e-12)
    on = system.contacts.at(out.t).points.active
    got = np.where(on[:, None], np.concatenate([v.forces.force for v in out.vehicles]), 0.0)
    inverse = np.linalg.inv(jacobian)
    bound = 2 * np.abs(inverse).sum(axis=1).max() * (system.tolerance + 1e-12) * (
        system.force_scale)
    assert np.abs(got - expected).max() <= bound


def _spoiled(system, state, compliance_factor, sensitivity_factor):
    """``state`` with a kept Newton matrix formed from its compliance and sensitivities
    scaled by the given factors (same wheels, same h: the solver uses it as it is)."""
    kept = state.newton
    compliance = RailCompliance(kept.compliance.matrix * compliance_factor,
                                kept.compliance.active, kept.compliance.h)
    sensitivity = tuple(None if s is None else
                        VehicleSensitivity(s.matrix * sensitivity_factor, s.wheels, s.h)
                        for s in state.sensitivity)
    newton = NewtonMatrix.factor(compliance, sensitivity, system.contacts.slots,
                                 kept.active)
    return replace(state, sensitivity=sensitivity, newton=newton)


def _agree_within_the_residuals(system, before, h, good, other):
    """Both steps' forces equal to ``‖(I − D·G)⁻¹‖∞ × 2·tolerance × load`` (times 2 for
    D's difference quotients): each is converged to the tolerance."""
    _, jacobian = _condensed_solve(system, before, h, 1e-12)
    bound = 2 * np.abs(np.linalg.inv(jacobian)).sum(axis=1).max() * 2 * system.tolerance * (
        system.force_scale)
    for a, b in zip(good.vehicles, other.vehicles, strict=True):
        assert np.abs(a.forces.force - b.forces.force).max() <= bound


def test_a_kept_compliance_far_off_is_corrected_by_the_secant_pairs(run):
    """A kept Newton matrix formed with G = 0 (the vehicles' D right): the secant pairs
    (the carried ones in the first Newton step, this step's in the later ones) make the
    Jacobian right on the directions taken, so the step converges without building G, in
    at most one iteration more than with the good matrix, to the same forces; with the
    pairs of the steps before and without them."""
    system, history = run
    before, _, out = history[13]
    h = STEPS[13]
    assert before.newton.serves(system.contacts.at(out.t).points.active, h,
                                before.sensitivity)
    assert len(before.secant) > 0
    for state in (_spoiled(system, before, 0.0, 1.0),
                  replace(_spoiled(system, before, 0.0, 1.0), secant=None)):
        _, spoiled = system.step(state, h)
        assert (spoiled.compliance_updates, spoiled.jacobian_updates) == (0, 0)
        assert spoiled.iterations <= out.iterations + 1
        _agree_within_the_residuals(system, before, h, out, spoiled)


def test_a_slow_iteration_rebuilds_g_then_d(run):
    """A kept Newton matrix with every vehicle's D scaled by −100 and no pairs carried:
    the residual falls by less than a factor 10, the solver first rebuilds G at this
    step's points (no help), then re-differentiates the vehicles, and converges to the
    forces of the good matrix (the stale matrix costs iterations, never accuracy)."""
    system, history = run
    before, _, out = history[13]
    h = STEPS[13]
    _, spoiled = system.step(_without_pairs(_spoiled(system, before, 1.0, -100.0)), h)
    assert (spoiled.compliance_updates, spoiled.jacobian_updates) == (1, 1)
    assert spoiled.iterations > out.iterations
    _agree_within_the_residuals(system, before, h, out, spoiled)


def _without_pairs(state):
    """``state`` with no secant pairs to carry."""
    return replace(state, secant=None)


def _recording_differences(monkeypatch) -> list[tuple[np.ndarray, tuple]]:
    """The wheel masks the solver asks ``rail_sensitivity`` to differentiate, in order, each
    with the call's other arguments."""
    from cosim.monolithic import system as system_module

    asked: list[tuple[np.ndarray, tuple]] = []
    real = system_module.rail_sensitivity

    def recording(vehicle, state, h, rail, ground_acc, wheels, *rest):
        asked.append((np.array(wheels, dtype=bool),
                      (vehicle, state, h, np.array(rail), ground_acc, rest)))
        return real(vehicle, state, h, rail, ground_acc, wheels, *rest)

    monkeypatch.setattr(system_module, "rail_sensitivity", recording)
    return asked


def test_a_wheelset_coming_onto_the_bridge_is_differentiated_alone(run, monkeypatch):
    """At the step where the second wheelset comes onto the deck, the first vehicle's kept
    sensitivity (of the first wheelset) is extended by differences of the new wheels' rail
    motion only: the differentiation is asked for those wheels, the kept columns stay as
    they were, bit for bit, and the new ones are those of a differentiation of every wheel
    on the bridge at the same rail motion."""
    system, history = run
    slots = system.contacts.slots[0]

    def active(i):
        return system.contacts.at(history[i][2].t).points.active[slots]

    k = next(i for i in range(1, len(STEPS)) if active(i).sum() > active(i - 1).sum()
             and STEPS[i] == STEPS[i - 1])
    before = history[k][0]
    kept = before.sensitivity[0]
    on = active(k)
    assert kept is not None and kept.h == STEPS[k] and not kept.wheels[on].all()
    asked = _recording_differences(monkeypatch)
    new, _ = system.step(before, STEPS[k])
    assert len(asked) == 1
    wanted, (vehicle, state, h, rail, ground_acc, rest) = asked[0]
    assert np.array_equal(wanted, on & ~kept.wheels)
    got = new.sensitivity[0]
    assert np.array_equal(got.wheels, kept.wheels | on)
    old_columns = np.repeat(kept.wheels, RAIL_COMPONENTS)
    assert np.array_equal(got.matrix[:, old_columns], kept.matrix[:, old_columns])
    everyone = rail_sensitivity(vehicle, state, h, rail, ground_acc, on, *rest)
    new_columns = np.repeat(wanted, RAIL_COMPONENTS)
    assert np.any(everyone[:, new_columns])
    assert np.array_equal(got.matrix[:, new_columns], everyone[:, new_columns])


def test_a_slow_iteration_differentiates_every_wheel_on_the_bridge_again(run, monkeypatch):
    """The slow iteration of ``test_a_slow_iteration_rebuilds_g_then_d`` (D spoiled, G
    rebuilt first): its re-differentiation is asked for every wheel on the bridge, not only
    those the kept sensitivity lacks (it covers them all)."""
    system, history = run
    before, _, out = history[13]
    h = STEPS[13]
    asked = _recording_differences(monkeypatch)
    system.step(_without_pairs(_spoiled(system, before, 1.0, -100.0)), h)
    on = system.contacts.at(out.t).points.active[system.contacts.slots[0]]
    assert asked and np.array_equal(asked[0][0], on) and on.any()


def _iterations(system, tolerance, monkeypatch, pairs="solver"):
    """Newton iterations of the fixture's run solved to ``tolerance`` with the secant pairs
    as the solver takes them ("solver"), every pair kept at every Newton step ("always"),
    this step's alone ("own") or none (the kept matrix alone, "none")."""
    from cosim.monolithic import secant as secant_module
    from cosim.monolithic import system as system_module

    solver = _with_tolerance(system, tolerance)
    with monkeypatch.context() as patch:
        step = secant_module.SecantPairs.step
        if pairs == "always":
            patch.setattr(secant_module.SecantPairs, "step",
                          lambda self, newton, r, follows, newest=0:
                          step(self, newton, r, follows, secant_module.KEEP))
        elif pairs == "none":
            patch.setattr(secant_module.SecantPairs, "step",
                          lambda self, newton, r, *rest: (newton.solve(r), self))
        elif pairs == "own":
            patch.setattr(system_module._ContactSolve, "_carried_pairs",
                          lambda self: secant_module.SecantPairs.empty(self.rows, self.h))
        state, total = solver.initial_state(), 0
        for h in STEPS:
            state, out = solver.step(state, h)
            total += out.iterations
    return total


def test_the_pairs_of_the_steps_before_enter_the_first_newton_step(run, monkeypatch):
    """Over the run: solved to 1e-10, fewer iterations than with every kept pair at every
    Newton step (near the solution the pairs of earlier steps hold the iteration to their
    Jacobian) and than with the kept matrix alone; to 1e-5 (the paper case's tolerance,
    whose steps have one or two Newton steps), fewer than with this step's pairs alone."""
    system, _ = run
    assert system.tolerance == 1e-10
    chosen = _iterations(system, 1e-10, monkeypatch)
    assert chosen < _iterations(system, 1e-10, monkeypatch, "always")
    assert chosen < _iterations(system, 1e-10, monkeypatch, "none")
    assert _iterations(system, 1e-5, monkeypatch) < _iterations(system, 1e-5, monkeypatch,
                                                                 "own")


def test_a_step_is_a_function_of_its_state(run):
    """Stepping one state twice, and again after a step from it that failed (one iteration
    allowed), gives the same outputs bit for bit and leaves the state's pairs as they were
    (the pairs are values: a retried step repeats)."""
    from cosim.errors import ConvergenceError

    system, history = run
    before = history[9][0]
    kept = [x.copy() for x in (before.secant.s, before.secant.w, before.secant.b,
                               before.secant.sb)]
    first = system.step(before, STEPS[9])
    failing = copy.copy(system)
    failing.max_iterations = 1
    with pytest.raises(ConvergenceError):
        failing.step(before, STEPS[9])
    for again in (system.step(before, STEPS[9]), system.step(before, STEPS[9])):
        for a, b in zip(first[1].vehicles, again[1].vehicles, strict=True):
            np.testing.assert_array_equal(a.forces.force, b.forces.force, strict=True)
        np.testing.assert_array_equal(first[0].bridge.u, again[0].bridge.u)
        np.testing.assert_array_equal(first[0].secant.s, again[0].secant.s)
    for x, k in zip((before.secant.s, before.secant.w, before.secant.b, before.secant.sb),
                    kept, strict=True):
        np.testing.assert_array_equal(x, k)


def test_pairs_restart_when_the_wheels_on_the_bridge_or_h_change(run):
    """A step keeps the pairs of the step before and adds one for each evaluation after
    its first (the newest KEEP kept); where the wheels on the bridge or h change it starts
    from none, on the new active components."""
    from cosim.monolithic.secant import KEEP

    system, history = run
    restarts = 0
    for (before, after, out), h in zip(history[1:], STEPS[1:], strict=True):
        rows = np.flatnonzero(np.repeat(system.contacts.at(out.t).points.active, 3))
        np.testing.assert_array_equal(after.secant.rows, rows)
        assert after.secant.h == h
        carried = len(before.secant) if before.secant.serve(rows, h) else 0
        restarts += not carried
        assert len(after.secant) == min(carried + out.iterations - 1, KEEP)
    assert restarts >= 2  # the second wheelset's entry and the change of h


def _with_tolerance(system, tolerance):
    """``system`` solving to another tolerance (the same models)."""
    other = copy.copy(system)
    other.tolerance = tolerance
    return other


def test_sensitivities_from_the_vehicle_alone_as_a_batch_are_its_own(run):
    """``rail_sensitivity`` with the vehicle as a batch of its own (what the solver passes)
    gives the matrix of its own steps bit for bit, with and without the base forces."""
    from vehicle_fmu.batch import VehicleBatch

    system, history = run
    state = history[9][0]
    h, acc = STEPS[9], np.array([0.3, -0.2, 0.1])
    rng = np.random.default_rng(31)
    for m, v in enumerate(system.vehicles):
        rail = rng.normal(0.0, 1e-4, (v.n_wheels, RAIL_COMPONENTS))
        on = np.arange(v.n_wheels) % 3 != 1
        base = v.step(state.vehicles[m], h, unpack_rail(rail), acc)[1].force
        batch = VehicleBatch([v])
        for forces in (None, base):
            np.testing.assert_array_equal(
                rail_sensitivity(v, state.vehicles[m], h, rail, acc, on, forces, batch),
                rail_sensitivity(v, state.vehicles[m], h, rail, acc, on, forces), strict=True)
