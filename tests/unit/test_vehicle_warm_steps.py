"""Warm vehicle steps: a step repeated from the same start state under a corrected rail
motion, started from the last solution and its Newton factors (``VehicleModel.step(...,
warm=True)``, ``VehicleBatch.step(..., warm=True)``).

Reference: the same step from scratch, whose result depends on its arguments only. A warm
step stops only when the error its last increment leaves is below a thousandth of the
Newton tests (``WARM_TIGHTENING``), so the two agree within the error of the step from
scratch itself: its last increment bh²·Δẍ is below ``tol`` = 1e-10 m, and at the rates at
which it keeps its matrix (each increment at most ``REFRESH_RATE`` = 0.25 of the one before)
the error left is at most tol·0.25/0.75 = tol/3 in the coordinates and (tol/3)/bh² in the
accelerations, which a wheelset's inertia carries into the normal forces (m·Δẍ, m the
wheelset's mass with its share of the bogie and car body: the vehicle's mass over its four
wheelsets). The bounds asserted are those, doubled (both sides err); they rest on that
rate, which the iteration's stopping test does not itself check. Where a warm step cannot
be taken (another start state, another step size, no step before) or its factors do not
serve, the step is the one from scratch, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from vehicle_step_support import assert_same_step, fleet_rails, own_step, three_vehicles

import vehicle_fmu.model as vehicle_model
from cosim.paths import REPO_ROOT
from vehicle_fmu.batch import VehicleBatch
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import WARM_STEP_TOLERANCE, VehicleStepError
from vehicle_fmu.newton_kernel import REFRESH_RATE

TOL = 1e-10


@pytest.fixture(scope="module")
def vehicles():
    return three_vehicles()


def _bounds(model, h: float) -> tuple[float, float]:
    """(coordinates [m, rad], forces [N]) within which a warm step of size ``h`` [s] (at a
    constant step size: β = 2/3) and the step from scratch agree (the module docstring)."""
    bh = 2.0 / 3.0 * h
    share = model.layout.mass.sum() / 4
    left = TOL * REFRESH_RATE / (1.0 - REFRESH_RATE)
    return 2 * left, 2 * left / bh**2 * share


def _assert_close(got, want, model, h: float) -> None:
    dq, df = _bounds(model, h)
    (s_a, w_a), (s_b, w_b) = got, want
    np.testing.assert_allclose(s_a.q, s_b.q, rtol=0, atol=dq)
    np.testing.assert_allclose(s_a.normal_force, s_b.normal_force, rtol=0, atol=df)
    np.testing.assert_allclose(w_a.force, w_b.force, rtol=0, atol=df)
    np.testing.assert_array_equal(w_a.in_contact, w_b.in_contact)
    np.testing.assert_array_equal(s_a.q_prev, s_b.q_prev)
    assert (s_a.t, s_a.t0, s_a.k, s_a.h_prev) == (s_b.t, s_b.t0, s_b.k, s_b.h_prev)


@pytest.fixture
def kernel_calls(monkeypatch):
    """Whether each compiled single step reused factors (``reuse``), in call order (the
    model's ``step`` and the FMU slave's ``step_into``)."""
    import inspect

    calls = []

    def spy(name):
        kernel = getattr(vehicle_model, name)
        reuse_at = list(inspect.signature(kernel.py_func).parameters).index("reuse")

        def counted(*args):
            calls.append(bool(args[reuse_at]))
            return kernel(*args)

        monkeypatch.setattr(vehicle_model, name, counted)

    spy("bdf2_step")
    spy("bdf2_step_into")
    return calls


def test_warm_model_steps_agree_with_steps_from_scratch(vehicles, kernel_calls):
    """Twenty steps of a rigid and a Hertz vehicle (the rail under a wheel falling away in
    some of them), each taken three times from its start state under rail motions a coupling
    iteration apart: the repeats are warm, and each agrees with the step from scratch of a
    second, identical model."""
    for model in (vehicles[0], vehicles[2]):
        twin = vehicle_model.VehicleModel(model.params, model.track, model.speed,
                                          model.s_front0, contact=model.contact)
        state = model.equilibrium_state()
        twin.equilibrium_state()  # the same instants in the caches (uniform track: the
        # instant's arguments are kept from the first instant, to round-off)
        for n in range(20):
            h = 2e-3
            t = state.t + h
            acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
            m = 0 if model is vehicles[0] else 2
            for variant in range(3):
                rails = fleet_rails(t, n, variant)
                kernel_calls.clear()
                got = own_step(model, state, h, rails, m, acc, warm=True)
                assert kernel_calls == [variant > 0]
                want = own_step(twin, state, h, rails, m, acc)
                if variant == 0:
                    assert_same_step(got, want)
                else:
                    _assert_close(got, want, model, h)
            state = got[0]


def test_a_warm_step_needs_the_same_start_state_and_step_size(vehicles, kernel_calls):
    """After a step from ``start`` over 2 ms, a warm step from an equal state that is another
    object, or from ``start`` over 3 ms, is the step from scratch; from ``start`` over 2 ms
    it is warm."""
    model = vehicles[1]
    start = model.equilibrium_state()
    rails, acc = fleet_rails(2e-3, 0, 0), np.array([0.8, 0.6, 0.3])
    equal = vehicle_model.VehicleState.of_arrays(
        start.t, start.q.copy(), start.qd.copy(), start.qdd.copy(), start.normal_force.copy(),
        start.q_prev.copy(), start.qd_prev.copy(), start.h_prev, start.t0, start.k,
        start.contact_lost_at.copy())
    for state, h, warm in ((equal, 2e-3, False), (start, 3e-3, False), (start, 2e-3, True)):
        model.step(start, 2e-3, RailKinematics.zeros(8), acc)
        kernel_calls.clear()
        got = own_step(model, state, h, rails, 1, acc, warm=True)
        assert kernel_calls == [warm]
        if not warm:
            assert_same_step(got, own_step(model, state, h, rails, 1, acc))


def test_warm_steps_whose_factors_fail_are_taken_from_scratch(vehicles):
    """Factors that do not serve (overwritten with NaN here) make the warm iteration fail;
    the step is then the one from scratch, bit for bit, for the model and for the batch."""
    model = vehicles[0]
    state = model.equilibrium_state()
    rails, acc = fleet_rails(2e-3, 0, 0), np.array([0.8, 0.6, 0.3])
    model.step(state, 2e-3, RailKinematics.zeros(8), acc)
    model._factors[...] = np.nan
    assert_same_step(own_step(model, state, 2e-3, rails, 0, acc, warm=True),
                     own_step(model, state, 2e-3, rails, 0, acc))

    batch = VehicleBatch.of(vehicles)
    states = tuple(v.equilibrium_state() for v in vehicles)
    first = batch.step(states, 2e-3, fleet_rails(2e-3, 0, 0), acc)
    batch._factors[1] = np.nan
    again = batch.step(states, 2e-3, fleet_rails(2e-3, 0, 1), acc, np.ones(3, bool), first,
                       warm=True)
    assert_same_step((again.state(1), again.wheel_forces(1)),
                     own_step(vehicles[1], states[1], 2e-3, fleet_rails(2e-3, 0, 1), 1, acc))


def test_warm_batch_steps_agree_with_the_vehicles_own_steps(vehicles):
    """As the batch test: per step all three vehicles, then vehicles 0 and 2 again, warm,
    under another rail motion; the first call is bit for bit the own steps, the warm one
    agrees with them within the bounds, vehicle 1's kept result is unchanged, and a warm
    call without a previous step of the same start states is a call from scratch."""
    batch = VehicleBatch.of(vehicles)
    states = tuple(v.equilibrium_state() for v in vehicles)
    for n in range(30):
        h = 2e-3 if n < 15 else 3e-3
        t = states[0].t + h
        acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
        first = batch.step(states, h, fleet_rails(t, n, 0), acc, warm=True)
        again = batch.step(states, h, fleet_rails(t, n, 1), acc, np.array([True, False, True]),
                           first, warm=True)
        assert np.all(again.arrays.iterations > 0)
        for m, model in enumerate(vehicles):
            own = own_step(model, states[m], h, fleet_rails(t, n, 0), m, acc)
            assert_same_step((first.state(m), first.wheel_forces(m)), own)
            if m == 1:
                assert_same_step((again.state(m), again.wheel_forces(m)), own)
            else:
                _assert_close((again.state(m), again.wheel_forces(m)),
                              own_step(model, states[m], h, fleet_rails(t, n, 1), m, acc), model,
                              h)
        states = tuple(again.state(m) for m in range(3))


def test_a_warm_batch_step_that_does_not_converge_raises_the_models_own_error(vehicles):
    batch = VehicleBatch.of(vehicles)
    states = tuple(v.equilibrium_state() for v in vehicles)
    acc = np.array([0.8, 0.6, 0.3])
    first = batch.step(states, 2e-3, fleet_rails(2e-3, 0, 0), acc)
    with pytest.raises(VehicleStepError) as own:
        own_step(vehicles[0], states[0], 2e-3, fleet_rails(2e-3, 0, 1), 0, acc, max_iter=1)
    with pytest.raises(VehicleStepError) as batched:
        batch.step(states, 2e-3, fleet_rails(2e-3, 0, 1), acc, np.ones(3, bool), first,
                   max_iter=1, warm=True)
    assert str(batched.value) == str(own.value)


def test_the_vehicle_slave_steps_warm_when_told_to(kernel_calls):
    """The vehicle FMU's ``warm_steps`` parameter (default false): three iterations a macro
    step with restores, the repeats warm with it and from scratch without it, the outputs of
    the two slaves within the bounds. The study sets it by the coupling tolerance, and not
    under interface Newton (its finite differences of repeated steps)."""
    from pythonfmu import Fmi2Slave

    from cosim.scenario.config import load_scenario
    from cosim.study.cosim_backend import vehicle_start_values
    from cosim.study.setup import plan_run
    from vehicle_fmu.cosim_vehicle_slave import CosimVehicle

    slaves = []
    for warm in (True, False):
        slave = CosimVehicle(instance_name=f"v{warm}")
        assert slave.warm_steps is False
        slave.s_front0, slave.warm_steps = 4.3, warm
        slave.exit_initialization_mode()
        slaves.append(slave)
    by_name = {v.name: v.value_reference for v in slaves[0].vars.values()}
    rail_vrs = [by_name[f"wheel[{k}].{q}"] for k in range(1, 9)
                for q in ("uy", "uz", "vy", "vz", "ay", "az")]
    force_vrs = [by_name[f"wheel[{k}].F{c}"] for k in range(1, 9) for c in "xyz"]
    rng = np.random.default_rng(6)
    h = 5e-3
    _, df = _bounds(slaves[0]._model, h)
    for n in range(6):
        saved = [s._get_fmu_state() for s in slaves]
        for it in range(3):
            rail = [float(x) for x in 1e-4 * rng.normal(size=48)]
            forces = []
            for slave, state in zip(slaves, saved, strict=True):
                if it:
                    slave._set_fmu_state(state)
                slave.set_real(rail_vrs, rail)
                kernel_calls.clear()
                assert slave.do_step(n * h, h)
                assert kernel_calls == [slave.warm_steps and it > 0]
                forces.append(Fmi2Slave.get_real(slave, force_vrs))
            np.testing.assert_allclose(forces[0], forces[1], rtol=0, atol=df)

    for tolerance, acceleration, warm in ((WARM_STEP_TOLERANCE, "iqn-ils", True),
                                          (0.1 * WARM_STEP_TOLERANCE, "iqn-ils", False),
                                          (WARM_STEP_TOLERANCE, "newton", False)):
        scenario = load_scenario(REPO_ROOT / "examples" / "quick.toml").with_overrides(
            {"solver.tolerance": tolerance, "solver.acceleration": acceleration})
        assert vehicle_start_values(plan_run(scenario), 1)["warm_steps"] is warm


def test_the_rate_estimate_of_a_warm_stop_refuses_what_it_cannot_measure():
    """``_remaining``: zero after a zero increment; the slowest kept rate without an earlier
    increment; infinite (no stop) for an increment that does not contract, after a zero
    one, or with NaN."""
    from vehicle_fmu.newton_kernel import _remaining

    assert _remaining(0.0, 1e-9) == 0.0
    assert _remaining(1e-12, np.inf) == pytest.approx(1e-12 * REFRESH_RATE / (1 - REFRESH_RATE))
    assert _remaining(1e-12, 1e-9) == pytest.approx(1e-12 * 1e-3 / (1 - 1e-3))
    for last in (0.0, np.nan, 1e-12, 5e-13):
        assert _remaining(1e-12, last) == np.inf
    assert _remaining(np.nan, 1e-9) == np.inf


def test_a_warm_batch_call_without_a_mask_starts_from_the_previous_results(vehicles):
    """``stepped=None`` with a previous step steps every vehicle warm from that step's
    results: the same as with every vehicle in the mask."""
    acc = np.array([0.8, 0.6, 0.3])
    got = []
    for mask in (None, np.ones(3, bool)):
        batch = VehicleBatch.of(vehicles)
        states = tuple(v.equilibrium_state() for v in vehicles)
        first = batch.step(states, 2e-3, fleet_rails(2e-3, 0, 0), acc)
        got.append(batch.step(states, 2e-3, fleet_rails(2e-3, 0, 1), acc, mask, first,
                              warm=True))
    for a, b in zip(got[0].arrays, got[1].arrays, strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_monolithic_sensitivities_are_differences_about_a_base_from_scratch(monkeypatch):
    """With warm evaluations the vehicle sensitivities get no base forces from an
    evaluation (``rail_sensitivity`` steps its own base from scratch); at a tight tolerance
    the first evaluation's forces, from scratch, serve."""
    import cosim.monolithic.system as system_module
    from cosim.monolithic.train_setup import TrainOnBridge

    for tolerance in (WARM_STEP_TOLERANCE, 1e-10):
        bases = []
        sensitivity = system_module.rail_sensitivity

        def recorded(*args, _bases=bases, _real=sensitivity):
            _bases.append(args[6])  # the base forces (then the vehicle alone as a batch)
            return _real(*args)

        monkeypatch.setattr(system_module, "rail_sensitivity", recorded)
        system = TrainOnBridge(s_front0=3.0).monolithic(tolerance)
        state = system.initial_state()
        for _ in range(3):
            state, _ = system.step(state, 5e-3)
        assert bases
        assert all((b is None) == system.warm_steps for b in bases)
