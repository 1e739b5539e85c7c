"""The C vertical-plane vehicle FMU through FMPy: validation, statics, harmonic response,
rollback, and connection of a renamed, rescaled variant through a mapping file."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from fmu_support import vehicle_c_fmu, vendor_c_vehicle

from cosim.errors import ConfigurationError, SubsystemError
from cosim.fmu_build.c_vehicle import C_VEHICLE_PARAMETERS, build_c_vehicle
from cosim.interface import InterfaceMapping, check_fmu, wheel_name
from cosim.interface.connected_fmu import InterfaceFMU

P = {name: value for name, value, *_ in C_VEHICLE_PARAMETERS}
WHEELS = range(1, 9)
FZ = [wheel_name(k, "Fz") for k in WHEELS]


def _rail(fmu: InterfaceFMU, uz: float, vz: float, az: float) -> None:
    values = {}
    for k in WHEELS:
        values |= {wheel_name(k, "uz"): uz, wheel_name(k, "vz"): vz, wheel_name(k, "az"): az}
    fmu.set(values)


def test_vehicle_c_validates_and_conforms():
    """validate_fmu reports no problem and the FMU passes the interface check."""
    path = vehicle_c_fmu()
    assert validate_fmu(str(path)) == []
    check_fmu(path, "vehicle")


def test_vehicle_c_static_equilibrium():
    """At t = 0 every wheel pushes the rail down with a quarter of a wheelset's share of the
    weight, Fz = −m·g/8 (exact up to rounding), and the car body sits at the closed-form
    static deflection of the springs in series: m_c·g/(2 k2) + (m_c/2 + m_b)·g/(2 k1)."""
    fmu = InterfaceFMU(vehicle_c_fmu(), "vehicle", "veh")
    try:
        g = P["gravity"]
        total = P["mass_body"] + 2 * P["mass_bogie"] + 4 * P["mass_wheelset"]
        np.testing.assert_allclose(fmu.get_array(FZ), -total * g / 8, rtol=1e-12)
        sag = (P["mass_body"] * g / (2 * P["k_secondary"])
               + (P["mass_body"] / 2 + P["mass_bogie"]) * g / (2 * P["k_primary"]))
        assert fmu.get(["body.z"])["body.z"] == pytest.approx(-sag, rel=1e-12)
        s = fmu.get_array([wheel_name(k, "s") for k in WHEELS])
        front = P["bogie_semi_spacing"] + P["semi_wheelbase"]
        offsets = [0.0, 2 * P["semi_wheelbase"], 2 * P["bogie_semi_spacing"],
                   2 * front]
        expected = -P["front_overhang"] - np.array(offsets)
        np.testing.assert_allclose(s, np.repeat(expected, 2), atol=1e-12)
    finally:
        fmu.close()


def _bounce_amplitude(freq_hz: float) -> complex:
    """Car-body bounce over rail motion for in-phase harmonic rail motion at all wheels:
    the two-degree-of-freedom bounce system (body on two secondary suspensions, each bogie
    on two primary suspensions), solved in the frequency domain."""
    w = 2 * np.pi * freq_hz
    mc, mb = P["mass_body"], P["mass_bogie"]
    k1, c1, k2, c2 = P["k_primary"], P["c_primary"], P["k_secondary"], P["c_secondary"]
    z2 = k2 + 1j * w * c2
    z1 = k1 + 1j * w * c1
    a = np.array([[-w**2 * mc + 2 * z2, -2 * z2], [-z2, -w**2 * mb + z2 + 2 * z1]])
    rhs = np.array([0.0, 2 * z1])
    return np.linalg.solve(a, rhs)[0]


def test_vehicle_c_harmonic_bounce_response():
    """All rails moving together as A·sin(ωt) (1 mm, 1.5 Hz): after the transient the car
    body oscillates with the frequency-domain amplitude of the bounce system within 0.5 %
    (Newmark period error (ωh)²/12 ≈ 3e-6 at h = 2 ms; the transient has decayed by e^-8)."""
    amp, freq, h = 1e-3, 1.5, 2e-3
    w = 2 * np.pi * freq
    fmu = InterfaceFMU(vehicle_c_fmu(), "vehicle", "veh")
    try:
        static = fmu.get(["body.z"])["body.z"]
        steps = 4000
        body = np.empty(steps)
        for n in range(steps):
            t = (n + 1) * h
            _rail(fmu, amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w**2 * np.sin(w * t))
            fmu.do_step(n * h, h)
            body[n] = fmu.get(["body.z"])["body.z"] - static
    finally:
        fmu.close()
    tail = body[-int(2 / freq / h):]
    measured = 0.5 * (tail.max() - tail.min())
    assert measured == pytest.approx(abs(_bounce_amplitude(freq)) * amp, rel=5e-3)


def test_vehicle_c_rollback_is_bitwise():
    """Save, step with A, restore, step with A: identical bits, also through serialise."""
    fmu = InterfaceFMU(vehicle_c_fmu(), "vehicle", "veh")
    try:
        h = 1e-3
        for n in range(10):
            _rail(fmu, 1e-3 * n, 1e-3 / h, 0.0)
            fmu.do_step(n * h, h)
        state = fmu.save_state()
        blob = fmu.serialize_state(state)
        _rail(fmu, -2e-3, -0.5, 3.0)
        fmu.do_step(10 * h, h)
        first = fmu.get_array([*FZ, "body.z", "body.az"])
        fmu.restore_state(state)
        _rail(fmu, -2e-3, -0.5, 3.0)
        fmu.do_step(10 * h, h)
        np.testing.assert_array_equal(fmu.get_array([*FZ, "body.z", "body.az"]), first)
        again = fmu.deserialize_state(blob)
        fmu.restore_state(again)
        _rail(fmu, -2e-3, -0.5, 3.0)
        fmu.do_step(10 * h, h)
        np.testing.assert_array_equal(fmu.get_array([*FZ, "body.z", "body.az"]), first)
        fmu.free_state(state)
        fmu.free_state(again)
    finally:
        fmu.close()


def test_renamed_vehicle_connects_through_mapping(tmp_path):
    """A vendor-named FMU reporting forces in kN is refused without a mapping and, with the
    mapping file, gives the canonical FMU's forces in N (to rounding of the kN scaling)."""
    vendor, mapping_file = vendor_c_vehicle()
    assert validate_fmu(str(vendor)) == []
    with pytest.raises(ConfigurationError):
        check_fmu(vendor, "vehicle")
    mapping = InterfaceMapping.load(mapping_file)
    mapped = InterfaceFMU(vendor, "vehicle", "vendor", mapping=mapping)
    plain = InterfaceFMU(vehicle_c_fmu(), "vehicle", "plain")
    try:
        h = 1e-3
        for n in range(50):
            for fmu in (mapped, plain):
                _rail(fmu, -1e-3 * np.sin(n / 7), 0.0, 0.0)
                fmu.do_step(n * h, h)
            np.testing.assert_allclose(mapped.get_array(FZ), plain.get_array(FZ), rtol=1e-13)
        assert mapped.get([wheel_name(3, "s")]) == plain.get([wheel_name(3, "s")])
    finally:
        mapped.close()
        plain.close()


def test_vehicle_c_refuses_to_set_outputs():
    """fmi2Set* on an output (a wheel output, a monitor, wheel[k].track, on_bridge) is an
    fmi2Error with the reason logged, and changes nothing: also not the inputs named before
    the output in the same call."""
    fmu = InterfaceFMU(vehicle_c_fmu(), "vehicle", "veh")
    try:
        names = [*FZ, "body.z", wheel_name(1, "uz")]
        before = fmu.get_array(names)
        for name, value in ((wheel_name(1, "Fz"), 123.0), ("body.z", 1.0),
                            (wheel_name(3, "track"), 7), (wheel_name(2, "on_bridge"), True)):
            with pytest.raises(SubsystemError, match="is an output and cannot be set"):
                fmu.set({name: value})
        with pytest.raises(SubsystemError, match="is an output"):
            fmu.set({wheel_name(1, "uz"): 0.5, wheel_name(2, "Fz"): 1.0})
        np.testing.assert_array_equal(fmu.get_array(names), before)
        assert fmu.get([wheel_name(3, "track"), wheel_name(2, "on_bridge")]) == {
            wheel_name(3, "track"): 1, wheel_name(2, "on_bridge"): False}
        fmu.set({wheel_name(1, "uz"): 0.5})  # inputs stay settable
        assert fmu.get([wheel_name(1, "uz")]) == {wheel_name(1, "uz"): 0.5}
    finally:
        fmu.close()


@pytest.mark.parametrize(("name", "value"), [(wheel_name(1, "uz"), float("nan")),
                                           ("ground.a_up", float("inf"))])
def test_vehicle_c_refuses_a_step_with_a_non_finite_input(name, value):
    """A NaN rail input or an infinite ground acceleration: fmi2DoStep is an fmi2Error with
    the reason logged, and the state is that before the step (it had returned fmi2OK with a
    state NaN for good): with the input finite again the step gives what an untouched
    instance gives. A step of infinite size is refused too."""
    fmu = InterfaceFMU(vehicle_c_fmu(), "vehicle", "veh", parameters={"s_front0": 50.0})
    reference = InterfaceFMU(vehicle_c_fmu(), "vehicle", "ref", parameters={"s_front0": 50.0})
    try:
        before = fmu.get_array(FZ)
        fmu.set({name: value})
        with pytest.raises(SubsystemError, match="non-finite state"):
            fmu.do_step(0.0, 0.005)
        np.testing.assert_array_equal(fmu.get_array(FZ), before)
        with pytest.raises(SubsystemError, match="positive and finite"):
            fmu.do_step(0.0, float("inf"))
        fmu.set({name: 0.0})
        fmu.do_step(0.0, 0.005)
        reference.do_step(0.0, 0.005)
        np.testing.assert_array_equal(fmu.get_array(FZ), reference.get_array(FZ))
    finally:
        fmu.close()
        reference.close()


def test_vehicle_c_refuses_a_serialised_state_of_another_build(tmp_path):
    """Two builds (here the kN variant and the N build) have the same state layout but
    different GUIDs: a serialised state of one is refused by the other, naming both GUIDs
    (it would report forces in the other build's unit); the same build accepts it."""
    other = build_c_vehicle(tmp_path / "other.fmu", force_unit="kN")
    mine = InterfaceFMU(vehicle_c_fmu(), "vehicle", "mine")
    kn = InterfaceMapping.from_dict({"variables": {
        f"wheel[{{k}}].F{c}": {"name": f"wheel[{{k}}].F{c}", "unit": "kN", "scale": 1000.0}
        for c in "xyz"}})
    theirs = InterfaceFMU(other, "vehicle", "theirs", mapping=kn)
    try:
        state = theirs.save_state()
        blob = theirs.serialize_state(state)
        theirs.free_state(state)
        with pytest.raises(SubsystemError, match="another build of this FMU") as info:
            mine.deserialize_state(blob)
        assert theirs.model_description.guid in str(info.value)
        assert mine.model_description.guid in str(info.value)
        again = theirs.deserialize_state(blob)
        theirs.restore_state(again)
        theirs.free_state(again)
    finally:
        mine.close()
        theirs.close()


def test_vehicle_c_refuses_a_pre_initialisation_state_after_initialisation():
    """A state taken in initialisation mode (no equilibrium, parameters still open) cannot
    be restored into the initialised instance: fmi2Error, logged, and the instance goes
    on as before (parameters still refused, the same step as an untouched instance)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cosim.master import fmi_logging

    path = vehicle_c_fmu()
    md = read_model_description(str(path))
    messages: list[str] = []
    fmi_logging.register("pre_init", lambda status, text: messages.append(text))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="pre_init")
    reference = InterfaceFMU(path, "vehicle", "reference")
    try:
        slave.instantiate(callbacks=fmi_logging.shared_callbacks(), loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        early = slave.getFMUstate()
        slave.exitInitializationMode()
        with pytest.raises(Exception, match="fmi2SetFMUstate") as info:
            slave.setFMUstate(early)
        assert getattr(info.value, "status", None) == 3  # fmi2Error
        assert messages[-1] == ("a state taken before initialisation cannot be restored after "
                                "fmi2ExitInitializationMode")
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        with pytest.raises(Exception, match="fmi2SetReal"):
            slave.setReal([vrs["mass_body"]], [1.0])
        assert messages[-1] == f"parameter {vrs['mass_body']} cannot change after initialisation"
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        reference.do_step(0.0, 1e-3)
        np.testing.assert_array_equal(slave.getReal([vrs[n] for n in FZ]),
                                      reference.get_array(FZ))
        slave.freeFMUstate(early)
        slave.terminate()
    finally:
        slave.freeInstance()
        fmi_logging.unregister("pre_init")
        reference.close()
