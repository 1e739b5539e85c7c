"""The pythonfmu vehicle FMU through FMPy: validation, statics, rollback."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from fmu_support import vehicle_fmu

from cosim.interface import check_fmu, wheel_name
from cosim.interface.connected_fmu import InterfaceFMU
from vehicle_fmu.parameters import VehicleParameters

WHEELS = range(1, 9)
FORCES = [wheel_name(k, q) for k in WHEELS for q in ("Fx", "Fy", "Fz")]
STRAIGHT = {"radius": 0.0, "cant": 0.0}


def test_vehicle_fmu_validates_and_conforms():
    """validate_fmu reports no problem and the FMU passes the interface check."""
    path = vehicle_fmu()
    assert validate_fmu(str(path)) == []
    md = check_fmu(path, "vehicle")
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


def test_vehicle_fmu_static_wheel_loads_and_positions():
    """On straight level track at rest each wheel pushes down with m·g/8 (the equilibrium
    iteration stops at 1e-7 of the weight), no longitudinal force, and lateral forces that
    cancel on each wheelset (left–right symmetry); wheel positions follow the
    layout: front end at s_front0 − (position − 1)·spacing, wheelsets 2.25, 4.75, 20.25 and
    22.75 m behind it for the pioneer car (12.5 m half length, 9 m and 1.25 m semi-spacings)."""
    params = VehicleParameters.load("pioneer")
    fmu = InterfaceFMU(vehicle_fmu(), "vehicle", "veh", parameters={
        **STRAIGHT, "s_front0": 40.0, "position_in_train": 2, "vehicle_spacing": 25.0})
    try:
        out = fmu.get_array(FORCES).reshape(8, 3)
        s = fmu.get_array([wheel_name(k, "s") for k in WHEELS])
        on = fmu.get([wheel_name(k, "on_bridge") for k in WHEELS])
    finally:
        fmu.close()
    weight = params.total_mass * 9.81
    np.testing.assert_allclose(out[:, 2], -weight / 8, rtol=1e-6)
    np.testing.assert_allclose(out[:, 0], 0.0, atol=1e-6 * weight)
    np.testing.assert_allclose(out[0::2, 1], -out[1::2, 1], atol=1e-6 * weight)
    wheelsets = 15.0 - np.array([2.25, 4.75, 20.25, 22.75])
    np.testing.assert_allclose(s, np.repeat(wheelsets, 2), atol=1e-9)
    assert [bool(v) for v in on.values()] == [True] * 4 + [False] * 4


def _rail(fmu: InterfaceFMU, n: int) -> None:
    """A made-up smooth rail motion under every wheel at step n."""
    values = {}
    for k in WHEELS:
        phase = 0.3 * n + 0.1 * k
        values |= {wheel_name(k, "uz"): -1e-3 * np.sin(phase),
                   wheel_name(k, "vz"): -0.02 * np.cos(phase),
                   wheel_name(k, "az"): 0.4 * np.sin(phase),
                   wheel_name(k, "uy"): 2e-4 * np.sin(phase),
                   wheel_name(k, "vy"): 4e-3 * np.cos(phase),
                   wheel_name(k, "ay"): -0.08 * np.sin(phase)}
    values |= {"ground.a_east": 0.5 * np.sin(n), "ground.a_up": 0.1}
    fmu.set(values)


def _outputs(fmu: InterfaceFMU) -> np.ndarray:
    return fmu.get_array([*FORCES, "body.z", "body.az", "floor.ay", "floor.az"])


def test_vehicle_fmu_rollback_is_bitwise():
    """Step, save, step with input A, restore, step with A again: identical bits; the same
    through serialise/deserialise into a fresh instance. The vehicle is on a curved,
    canted bridge, so creep forces and the step history (BDF2) are exercised; the outputs
    must differ between save and the A step, or the test would prove nothing."""
    h = 5e-3
    params = {"s_front0": 60.0}
    fmu = InterfaceFMU(vehicle_fmu(), "vehicle", "veh", parameters=params)
    fresh = InterfaceFMU(vehicle_fmu(), "vehicle", "fresh", parameters=params)
    try:
        for n in range(5):
            _rail(fmu, n)
            fmu.do_step(n * h, h)
        saved = fmu.save_state()
        before = _outputs(fmu)
        blob = fmu.serialize_state(saved)
        _rail(fmu, 5)
        fmu.do_step(5 * h, h)
        first = _outputs(fmu)
        assert not np.array_equal(first, before)
        for n in range(6, 9):
            _rail(fmu, n)
            fmu.do_step(n * h, h)
        fmu.restore_state(saved)
        np.testing.assert_array_equal(_outputs(fmu), before)
        _rail(fmu, 5)
        fmu.do_step(5 * h, h)
        np.testing.assert_array_equal(_outputs(fmu), first)
        state = fresh.deserialize_state(blob)
        fresh.restore_state(state)
        _rail(fresh, 5)
        fresh.do_step(5 * h, h)
        np.testing.assert_array_equal(_outputs(fresh), first)
        fresh.free_state(state)
        fmu.free_state(saved)
    finally:
        fmu.close()
        fresh.close()


@pytest.mark.parametrize("bad", [{"contact": "glue"}, {"speed": -1.0}])
def test_vehicle_fmu_refuses_bad_parameters(bad):
    """Invalid parameters make initialisation fail with an error naming the FMU instance."""
    from cosim.errors import SubsystemError

    with pytest.raises(SubsystemError, match="veh"):
        InterfaceFMU(vehicle_fmu(), "vehicle", "veh", parameters=bad)


@pytest.mark.parametrize("bad", [{"contact": "glue"}, {"speed": -1.0}])
def test_the_master_stops_at_initialisation_when_the_slave_logs_its_failure(bad):
    """pythonfmu slaves cannot return an error from initialisation; they log it and refuse
    every step. The master's FMU subsystem stops at fmi2ExitInitializationMode with the
    logged reason, not at the first step as a discard (which a retry policy would halve
    in vain); no step is attempted."""
    from cosim.errors import SubsystemError
    from cosim.master.fmu import FmuSubsystem, StepDiscardedError

    sub = FmuSubsystem(vehicle_fmu(), "veh")
    from cosim.master.coupling import CoupledSystem

    CoupledSystem([sub], [], {})
    sub.setup(0.0, None, bad)
    try:
        with pytest.raises(SubsystemError, match="fmi2ExitInitializationMode") as info:
            sub.initialize()
        assert not isinstance(info.value, StepDiscardedError)
        assert "initialisation failed" in str(info.value)
    finally:
        sub.terminate()


def test_vehicle_fmu_starts_at_the_experiment_start_time():
    """fmi2SetupExperiment(startTime=1) through FMPy: after initialisation the contact
    points are those of t = 1 (as the C vehicle's: 10 m/s for 1 s), and the first step to
    1.01 moves them by v·h (no jump back to the t = 0 clock)."""
    params = {"speed": 10.0, "s_front0": 0.0}
    s_names = [wheel_name(k, "s") for k in WHEELS]
    late = InterfaceFMU(vehicle_fmu(), "vehicle", "late", parameters=params, start_time=1.0)
    try:
        s0 = late.get_array(s_names)
        assert s0[0] == pytest.approx(7.75, abs=1e-9)
        assert late.get([wheel_name(1, "on_bridge")])[wheel_name(1, "on_bridge")]
        fz0 = late.get_array([wheel_name(k, "Fz") for k in WHEELS])
        late.do_step(1.0, 0.01)
        np.testing.assert_allclose(late.get_array(s_names) - s0, 0.1, rtol=1e-9)
        fz1 = late.get_array([wheel_name(k, "Fz") for k in WHEELS])
        assert np.max(np.abs(fz1 - fz0)) < 1e-3 * np.max(np.abs(fz0))
    finally:
        late.close()


@pytest.mark.parametrize("kind", ["vehicle", "vehicle_c", "bridge"])
def test_a_step_that_does_not_start_at_the_fmus_own_time_is_refused(kind):
    """FMI 2.0 steps an FMU from where it is: a step from another time (0.5 s where the FMU
    started at 1 s, or a step skipping 0.02 s) is refused with fmi2Error and changes
    nothing; the step from the FMU's own time then goes. The slaves had stepped the state
    they hold with the running motion of the time they were given."""
    from fmu_support import bridge_fmu, vehicle_c_fmu

    from cosim.errors import SubsystemError

    if kind == "bridge":
        fmu = InterfaceFMU(bridge_fmu(8), "bridge", f"clock_{kind}", start_time=1.0)
    else:
        path = vehicle_fmu() if kind == "vehicle" else vehicle_c_fmu()
        fmu = InterfaceFMU(path, "vehicle", f"clock_{kind}",
                           parameters={"speed": 10.0, "s_front0": 0.0}, start_time=1.0)
    probe = "deck_mid.uz" if kind == "bridge" else wheel_name(1, "s")
    try:
        before = fmu.get([probe])[probe]
        with pytest.raises(SubsystemError,
                           match=r"starts at t = 0\.5 s, but this FMU is at t = 1 s"):
            fmu.do_step(0.5, 0.01)
        assert fmu.get([probe])[probe] == before
        fmu.do_step(1.0, 0.01)
        with pytest.raises(SubsystemError, match=r"starts at t = 1\.03 s, but this FMU is at"):
            fmu.do_step(1.03, 0.01)
        fmu.do_step(1.01, 0.01)
    finally:
        fmu.close()


def test_vehicle_fmu_refuses_to_set_the_wheel_track_output():
    """fmi2SetInteger on the output wheel[3].track fails and leaves the track parameter
    (and so every wheel's track output) as it was."""
    from cosim.errors import SubsystemError

    fmu = InterfaceFMU(vehicle_fmu(), "vehicle", "veh", parameters={**STRAIGHT, "track": 2})
    try:
        with pytest.raises(SubsystemError, match="fmi2SetInteger"):
            fmu.set({wheel_name(3, "track"): 7})
        fmu.do_step(0.0, 0.01)
        tracks = fmu.get([wheel_name(k, "track") for k in WHEELS])
        assert list(tracks.values()) == [2] * 8
    finally:
        fmu.close()


def test_a_set_the_vehicle_cannot_take_is_logged_and_changes_nothing():
    """fmi2SetReal of an output (with an input in the same call) and fmi2SetInteger of a
    fixed parameter after initialisation: each logged at error level and nothing of the call
    set, and the instance steps on as an untouched one. pythonfmu cannot return fmi2Error
    from fmi2Set* (an exception there became fmi2Fatal, "'NoneType' object is not
    callable", after which an instance may not even be freed), so the call returns fmi2OK
    (docs/interface.md §5)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cosim.master import fmi_logging
    from cosim.master.pythonfmu_exit import instantiating

    path = vehicle_fmu()
    md = read_model_description(str(path))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    messages: list[tuple[int, str]] = []
    fmi_logging.register("refusing", lambda status, text: messages.append((status, text)))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="refusing")
    reference = InterfaceFMU(path, "vehicle", "reference", parameters={"s_front0": 50.0})
    fz = [wheel_name(k, "Fz") for k in WHEELS]
    try:
        with instantiating(slave, md.generationTool):
            slave.instantiate(callbacks=fmi_logging.shared_callbacks(), loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.setReal([vrs["s_front0"]], [50.0])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        before = slave.getReal([vrs[n] for n in fz])
        slave.setReal([vrs["wheel[1].uz"], vrs["wheel[1].Fz"]], [0.01, 1.0])
        assert messages[-1] == (3, "fmi2SetReal: wheel[1].Fz is an output and cannot be set; "
                                   "nothing of this call was set")
        assert slave.getReal([vrs[n] for n in fz]) == before
        slave.setInteger([vrs["track"]], [2])
        assert messages[-1] == (3, "fmi2SetInteger: track is a fixed parameter: it is set "
                                   "before fmi2ExitInitializationMode; nothing of this call "
                                   "was set")
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        reference.do_step(0.0, 1e-3)
        np.testing.assert_array_equal(slave.getReal([vrs[n] for n in fz]),
                                      reference.get_array(fz))
        slave.terminate()
    finally:
        slave.freeInstance()
        fmi_logging.unregister("refusing")
        reference.close()
