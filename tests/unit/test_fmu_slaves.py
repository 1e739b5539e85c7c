"""The slave classes built directly (no FMI): slot count, state save/restore semantics."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from bridge_fmu.cosim_bridge_slave import CosimBridge, slot_count
from vehicle_fmu.cosim_vehicle_slave import CosimVehicle


def test_slot_count_is_read_from_the_instance_resources(tmp_path):
    """Each instance reads n_contacts from its own resources folder; 80 without the file."""
    (tmp_path / "cosim_bridge_structure.toml").write_text("n_contacts = 3\n")
    assert slot_count(str(tmp_path)) == 3
    assert slot_count(None) == 80
    slave = CosimBridge(instance_name="b", resources=str(tmp_path))
    names = {v.name for v in slave.vars.values()}
    assert "contact[3].Fz" in names and "contact[4].Fz" not in names


def _vehicle() -> CosimVehicle:
    slave = CosimVehicle(instance_name="v")
    slave.radius, slave.cant, slave.s_front0 = 0.0, 0.0, 30.0
    slave.exit_initialization_mode()
    return slave


def _step(slave: CosimVehicle, n: int, h: float = 5e-3) -> np.ndarray:
    slave._rail[:, 1] = -1e-3 * np.sin(0.5 * n)  # uz under every wheel
    slave._rail[:, 5] = 2.5e-4 * np.sin(0.5 * n) / h**2
    slave.do_step(n * h, h)
    return np.concatenate([slave._out.ravel(), slave._monitor])


def test_state_is_copied_on_save_and_on_restore():
    """A state restored, stepped and restored again reproduces the first continuation bit
    for bit (restore copies, so stepping cannot alter the saved state), and the buffers the
    FMI getters read are the ones restored (updated in place)."""
    slave = _vehicle()
    for n in range(3):
        _step(slave, n)
    state = slave._get_fmu_state()
    out_buffer = slave._out
    first = _step(slave, 3)
    slave._set_fmu_state(state)
    assert slave._out is out_buffer
    again = _step(slave, 3)
    slave._set_fmu_state(state)
    np.testing.assert_array_equal(_step(slave, 3), first)
    np.testing.assert_array_equal(again, first)


def test_state_serialises_to_bytes_with_pickle():
    """The serialised state is binary (pickle) and restores the same continuation."""
    slave = _vehicle()
    _step(slave, 0)
    blob = CosimVehicle._fmu_state_to_bytes(slave._get_fmu_state())
    assert isinstance(blob, bytes) and blob[:1] == pickle.PROTO
    first = _step(slave, 1)
    slave._set_fmu_state(CosimVehicle._fmu_state_from_bytes(blob))
    np.testing.assert_array_equal(_step(slave, 1), first)


def test_a_vehicle_step_writes_the_outputs_of_the_model_step():
    """The slave's step (``VehicleModel.step_into`` on its buffers) leaves in every buffer
    what ``VehicleModel.step`` and the slave's ``_publish`` give, bit for bit: the front
    wheels enter the bridge during the steps (the off-bridge rows of the rail input are not
    read), the rail under them moves, and every step is repeated twice warm from its
    restored start, as in a coupling iteration."""
    probe = CosimVehicle(instance_name="p")
    probe.exit_initialization_mode()
    first_wheel = float(probe._model.wheel_offsets[0])  # behind the front end [m]
    slaves = []
    for _ in range(2):
        slave = CosimVehicle(instance_name="v")
        # the first wheelset reaches the bridge 0.4 m (about 2.4 steps) into the run
        slave.s_front0, slave.warm_steps = first_wheel - 0.4, True
        slave.exit_initialization_mode()
        slaves.append(slave)
    stepped, reference = slaves
    h = 5e-3
    for n in range(6):
        saved = [slave._get_fmu_state() for slave in slaves]
        for repeat in range(3):
            rail = 1e-4 * np.sin(np.arange(64) + n + 0.1 * repeat).reshape(8, 8)
            for slave, state in zip(slaves, saved, strict=True):
                slave._set_fmu_state(state)
                slave._rail[...] = rail
                slave._ground[:] = [0.1, -0.2, 0.05 * n]
            assert stepped.do_step(n * h, h)
            instant = reference._instant_at((n + 1) * h)
            kinematics = instant.rail_kinematics(reference._rail)
            reference._state, wheel = reference._model.step(
                reference._state, h, kinematics, reference._ground.copy(), warm=True)
            reference._publish(instant, wheel, kinematics)
            np.testing.assert_array_equal(stepped._buffers, reference._buffers)
    assert 0 < np.count_nonzero(stepped._on_bridge) < 8


def test_outputs_are_not_settable():
    """Outputs have no setter (pythonfmu then refuses fmi2SetReal on them)."""
    slave = CosimVehicle(instance_name="v")
    fz = next(v for v in slave.vars.values() if v.name == "wheel[1].Fz")
    uz = next(v for v in slave.vars.values() if v.name == "wheel[1].uz")
    assert fz.setter is None and uz.setter is not None
    uz.setter(0.25)
    assert slave._rail[0, 1] == pytest.approx(0.25)


def _causality(var) -> str:
    return var.causality.name


def test_no_output_has_a_setter_even_when_named_like_a_parameter():
    """pythonfmu gives a variable a setter of the slave attribute named like its last name
    part: ``wheel[k].track`` would write the parameter ``track``. No output of either slave
    has a setter (all outputs whose last name part is a parameter or attribute are
    covered, ``wheel[k].track`` among them), and setting ``wheel[3].track`` through the
    FMI Integer setter is refused (logged at error level) and leaves the parameter alone."""
    vehicle = CosimVehicle(instance_name="v")
    bridge = CosimBridge(instance_name="b")
    for slave in (vehicle, bridge):
        parameters = {v.name for v in slave.vars.values() if _causality(v) == "parameter"}
        outputs = [v for v in slave.vars.values() if _causality(v) == "output"]
        clashing = [v.name for v in outputs if v.local_name in parameters
                    or hasattr(slave, v.local_name)]
        if slave is vehicle:
            assert {f"wheel[{k}].track" for k in range(1, 9)} <= set(clashing)
        assert [v.name for v in outputs if v.setter is not None] == []
    track = next(v for v in vehicle.vars.values() if v.name == "wheel[3].track")
    vehicle.set_integer([track.value_reference], [7])
    assert "wheel[3].track is an output" in vehicle.log_queue[-1].msg
    assert vehicle.track == 1
    vehicle.exit_initialization_mode()
    assert vehicle._model.track_index == 1 and vehicle._track_out.tolist() == [1] * 8


def _started(start_time: float | None) -> CosimVehicle:
    slave = CosimVehicle(instance_name="v")
    slave.speed, slave.s_front0 = 10.0, 0.0
    if start_time is not None:
        slave.setup_experiment(start_time, None, None)
    slave.exit_initialization_mode()
    assert not slave._failure
    return slave


def test_the_model_clock_starts_at_the_experiment_start_time():
    """With fmi2SetupExperiment(startTime=1) the outputs after initialisation are those of
    t = 1 (contact points at s(1), the equilibrium there), and the first step to 1.01 is
    the model's step from that state: positions advance by v·h, forces stay continuous."""
    t0, h = 1.0, 0.01
    slave = _started(t0)
    model = slave._model
    points = model.wheel_points(t0)
    s_bridge = slave._s_bridge
    np.testing.assert_array_equal(slave._out[:, 0], points.s - s_bridge)
    assert slave._out[0, 0] == pytest.approx(7.75)  # 10 m/s for 1 s, front wheel 2.25 m in
    assert slave._on_bridge[0] and not slave._on_bridge[-1]  # at t = 0 all are off it
    equilibrium = model.equilibrium_state(t0)
    np.testing.assert_array_equal(slave._out[:, 3:], model.wheel_forces(equilibrium).force)
    assert slave._state.t == t0
    before = slave._out.copy()
    assert slave.do_step(t0, h)
    np.testing.assert_allclose(slave._out[:, 0] - before[:, 0], 10.0 * h, rtol=1e-12)
    assert slave._state.t == pytest.approx(t0 + h, abs=1e-15)
    _, wheel = model.step(equilibrium, h)
    np.testing.assert_array_equal(slave._out[:, 3:], wheel.force)
    fz = before[:, 5]
    assert np.max(np.abs(slave._out[:, 5] - fz)) < 1e-3 * np.max(np.abs(fz))


def test_start_time_zero_is_the_default():
    """An explicit start time 0 gives bit for bit the outputs and state of no
    fmi2SetupExperiment call (the former behaviour), also after a step."""
    plain, zero = _started(None), _started(0.0)
    np.testing.assert_array_equal(zero._buffers, plain._buffers)
    for slave in (plain, zero):
        assert slave.do_step(0.0, 5e-3)
    np.testing.assert_array_equal(zero._buffers, plain._buffers)
    np.testing.assert_array_equal(zero._state.q, plain._state.q)


def test_a_state_of_another_configuration_or_from_before_initialisation_is_refused():
    """States record the parameters of their instance: restoring one of an instance with
    another s_front0, one taken before initialisation, or bytes this slave did not write,
    into an initialised vehicle logs the reason at error level and restores nothing (the
    first had moved the wheels 20 m with OK, the second zeroed the outputs and made every
    later step a discard, the third was fmi2Fatal). Its own state, serialised and read
    back, restores as before."""
    a, b = _started(None), _started(None)
    b_setup = CosimVehicle(instance_name="c")
    b_setup.speed, b_setup.s_front0 = 10.0, -20.0
    b_setup.exit_initialization_mode()
    early = CosimVehicle(instance_name="early")._get_fmu_state()
    garbage = CosimVehicle._fmu_state_from_bytes(b"not a pickle")
    assert b.do_step(0.0, 0.01)
    before = b._out.copy()
    for state, reason in ((b_setup._get_fmu_state(), "other parameters (s_front0)"),
                          (early, "taken before initialisation"),
                          (garbage, "not a state of this FMU")):
        b._set_fmu_state(state)
        assert reason in b.log_queue[-1].msg and "nothing restored" in b.log_queue[-1].msg
        np.testing.assert_array_equal(b._out, before)
    own = CosimVehicle._fmu_state_from_bytes(CosimVehicle._fmu_state_to_bytes(
        a._get_fmu_state()))
    b._set_fmu_state(own)
    np.testing.assert_array_equal(b._out, a._out)
