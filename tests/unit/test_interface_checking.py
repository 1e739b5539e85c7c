"""The interface checker on model descriptions written from the C vehicle's variable table
(no compiler needed): mapping scales and offsets that give wrong values, units converted
through the FMU's own UnitDefinitions, interface names sharing one FMU variable, and the
capabilities, variabilities, start values and dependencies docs/interface.md requires."""

from __future__ import annotations

from dataclasses import replace

import pytest
from fmpy import read_model_description
from fmpy.model_description import BaseUnit, Unit

from cosim.errors import ConfigurationError
from cosim.fmu_build.c_vehicle import c_vehicle_variables
from cosim.fmu_build.model_description import FmuVariable, model_description_xml
from cosim.interface import (
    InterfaceMapping,
    bridge_variables,
    check_fmu,
    interface_problems,
    vehicle_variables,
    wheel_name,
)

CAPABILITIES = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
PRESCRIBED = {wheel_name(k, q) for k in range(1, 9) for q in ("s", "v", "y", "track",
                                                               "on_bridge", "Fx", "Fy")}


def _write(tmp_path, variables, capabilities=None, name="modelDescription.xml"):
    xml = model_description_xml("vehicle_c", "vehicle_c", "{0}", variables,
                                lambda n: [] if n in PRESCRIBED else None,
                                capabilities=capabilities or CAPABILITIES)
    path = tmp_path / name
    path.write_bytes(xml)
    return path


@pytest.fixture
def md(tmp_path):
    """The C vehicle's model description (conforming)."""
    return read_model_description(str(_write(tmp_path, c_vehicle_variables())))


def _problems(md, variables=None, require_rollback=True):
    mapping = InterfaceMapping.from_dict({"variables": variables or {}})
    return interface_problems(md, vehicle_variables(), mapping, require_rollback)


def _var(md, name):
    return next(v for v in md.modelVariables if v.name == name)


def test_the_c_vehicle_description_conforms(md):
    assert _problems(md) == []


def test_scale_or_offset_without_a_conversion_is_refused(md):
    """A scale or an offset on a variable the FMU declares in the interface unit, with the
    entry naming no unit or the SI unit, would silently rescale every value."""
    problems = _problems(md, {
        "wheel[1].Fz": {"name": "wheel[1].Fz", "scale": 1000.0},
        "wheel[2].Fz": {"name": "wheel[2].Fz", "unit": "N", "scale": 1000.0},
        "wheel[3].Fz": {"name": "wheel[3].Fz", "offset": 5.0},
        "wheel[4].uz": {"name": "wheel[4].uz", "unit": "m", "offset": 1e-3},
    })
    assert problems == [
        "'wheel[1].Fz' (wheel[1].Fz): scale 1000 on a variable in the interface unit 'N' "
        "(no conversion: expected 1)",
        "'wheel[2].Fz' (wheel[2].Fz): scale 1000 on a variable in the interface unit 'N' "
        "(no conversion: expected 1)",
        "'wheel[3].Fz' (wheel[3].Fz): offset 5 on a variable in the interface unit 'N' "
        "(no conversion: expected 0)",
        "'wheel[4].uz' (wheel[4].uz): offset 0.001 on a variable in the interface unit 'm' "
        "(no conversion: expected 0)",
    ]


def test_offset_on_a_scaled_unit_is_refused(md):
    """kN has no offset: an offset on a kN entry is reported like a wrong scale."""
    _var(md, "wheel[1].Fz").unit = "kN"
    md.unitDefinitions.append(Unit("kN", BaseUnit(kg=1, m=1, s=-2, factor=1000.0)))
    entry = {"name": "wheel[1].Fz", "unit": "kN", "scale": 1000.0}
    assert _problems(md, {"wheel[1].Fz": entry}) == []
    assert _problems(md, {"wheel[1].Fz": {**entry, "offset": 2.0}}) == [
        "'wheel[1].Fz' (wheel[1].Fz): offset 2 does not convert 'kN' to 'N' (expected 0)"]


def test_units_outside_the_table_are_checked_through_the_fmus_unit_definitions(md):
    """cm and lbf are not in the built-in table: their BaseUnit factor (and offset) in the
    FMU's UnitDefinitions gives the scale (and offset) the mapping must use; a unit with
    no definition cannot be checked and is refused."""
    md.unitDefinitions += [Unit("cm", BaseUnit(m=1, factor=0.01)),
                           Unit("lbf", BaseUnit(kg=1, m=1, s=-2, factor=4.4482216152605)),
                           Unit("m_datum", BaseUnit(m=1, factor=1.0, offset=0.25))]
    for name, unit in (("wheel[1].uz", "cm"), ("wheel[1].Fz", "lbf"), ("wheel[2].uz", "m_datum"),
                       ("wheel[3].uz", "furlong")):
        _var(md, name).unit = unit
    _var(md, "wheel[2].uz").start = "-0.25"  # 0 m
    good = {
        "wheel[1].uz": {"name": "wheel[1].uz", "unit": "cm", "scale": 0.01},
        "wheel[1].Fz": {"name": "wheel[1].Fz", "unit": "lbf", "scale": 4.4482216152605},
        "wheel[2].uz": {"name": "wheel[2].uz", "unit": "m_datum", "offset": 0.25},
    }
    assert _problems(md, good) == [
        "'wheel[3].uz' (wheel[3].uz): unit 'furlong', expected 'm'"]
    bad = {
        "wheel[1].uz": {"name": "wheel[1].uz", "unit": "cm", "scale": 0.001},
        "wheel[1].Fz": {"name": "wheel[1].Fz", "unit": "lbf"},
        "wheel[2].uz": {"name": "wheel[2].uz", "unit": "m_datum"},
        "wheel[3].uz": {"name": "wheel[3].uz", "unit": "furlong", "scale": 201.168},
    }
    assert _problems(md, bad) == [
        "'wheel[1].Fz' (wheel[1].Fz): scale 1 does not convert 'lbf' to 'N' (expected 4.44822)",
        "'wheel[1].uz' (wheel[1].uz): scale 0.001 does not convert 'cm' to 'm' "
        "(expected 0.01)",
        "'wheel[2].uz' (wheel[2].uz): offset 0 does not convert 'm_datum' to 'm' "
        "(expected 0.25)",
        "'wheel[3].uz' (wheel[3].uz): unit 'furlong' has no BaseUnit in the FMU's "
        "UnitDefinitions and is not a known unit: its conversion cannot be checked",
    ]


def test_the_fmus_own_definition_of_a_table_unit_wins(md):
    """An FMU that defines "mm" with an unexpected factor is checked against its own
    definition, not the table's (the FMU's values are in its units)."""
    _var(md, "wheel[1].uz").unit = "mm"
    md.unitDefinitions.append(Unit("mm", BaseUnit(m=1, factor=1e-2)))
    entry = {"name": "wheel[1].uz", "unit": "mm", "scale": 1e-3}
    assert _problems(md, {"wheel[1].uz": entry}) == [
        "'wheel[1].uz' (wheel[1].uz): scale 0.001 does not convert 'mm' to 'm' "
        "(expected 0.01)"]


def test_non_real_entries_take_no_conversion(md):
    """A scale, offset or unit on a Boolean or Integer entry is refused (InterfaceFMU would
    ignore it, the master refuses the connection)."""
    problems = _problems(md, {
        "wheel[1].on_bridge": {"name": "wheel[1].on_bridge", "scale": 2.0},
        "wheel[2].track": {"name": "wheel[2].track", "offset": 1.0},
        "wheel[3].track": {"name": "wheel[3].track", "unit": "1"},
    })
    assert problems == [
        "'wheel[1].on_bridge': Boolean variables take no unit, scale or offset (got unit "
        "None, scale 2, offset 0)",
        "'wheel[2].track': Integer variables take no unit, scale or offset (got unit None, "
        "scale 1, offset 1)",
        "'wheel[3].track': Integer variables take no unit, scale or offset (got unit '1', "
        "scale 1, offset 0)",
    ]


def test_interface_names_sharing_one_fmu_variable_are_refused(md):
    """All eight uz inputs mapped onto wheel[1].uz, and Fz onto the Fx output (which Fx
    itself keeps), are each one problem naming the interface variables."""
    problems = _problems(md, {"wheel[{k}].uz": "wheel[1].uz", "wheel[2].Fz": "wheel[2].Fx"})
    uz, fx = (_var(md, n).valueReference for n in ("wheel[1].uz", "wheel[2].Fx"))
    assert problems == [
        f"8 interface variables map onto one FMU variable (Real 'wheel[1].uz', valueReference "
        f"{uz}): " + ", ".join(f"wheel[{k}].uz" for k in range(1, 9)),
        f"2 interface variables map onto one FMU variable (Real 'wheel[2].Fx', valueReference "
        f"{fx}): wheel[2].Fx, wheel[2].Fz",
    ]


def test_aliases_count_as_one_variable(md):
    """Two FMU names with one value reference are one variable (FMI aliases)."""
    _var(md, "body.z").valueReference = _var(md, "wheel[1].s").valueReference
    problems = _problems(md, {"wheel[2].s": "body.z"})
    assert problems[-1].startswith("2 interface variables map onto one FMU variable (Real "
                                   "'body.z', 'wheel[1].s', valueReference"), problems
    assert problems[-1].endswith("wheel[1].s, wheel[2].s")


def test_mapping_entries_outside_the_interface_are_refused(md):
    """A bridge name (or a ninth wheel) in a vehicle's mapping names no vehicle variable."""
    assert _problems(md, {"contact[1].Fz": "F", "wheel[9].Fz": "F9"}) == [
        "mapping entry 'contact[1].Fz' is not a variable of this interface",
        "mapping entry 'wheel[9].Fz' is not a variable of this interface",
    ]


def test_variable_step_size_is_required(md):
    """canHandleVariableCommunicationStepSize="false" is refused, also without rollback."""
    md.coSimulation.canHandleVariableCommunicationStepSize = False
    want = ("canHandleVariableCommunicationStepSize is not 'true' (a refused step is retried "
            "with smaller steps)")
    assert _problems(md) == [want]
    assert _problems(md, require_rollback=False) == [want]


def test_variability_start_and_dependencies_are_checked(md):
    """A constant force output, a discrete input with start 0.5 and a position output
    without dependencies="" are each reported; the project builder declares them right."""
    _var(md, "wheel[1].Fz").variability = "constant"
    uz = _var(md, "wheel[2].uz")
    uz.variability, uz.start = "discrete", "0.5"
    next(u for u in md.outputs if u.variable.name == "wheel[3].s").dependencies = None
    assert _problems(md) == [
        "'wheel[1].Fz': variability 'constant', expected 'continuous'",
        "'wheel[2].uz': variability 'discrete', expected 'continuous'",
        "'wheel[2].uz': start 0.5, expected start=\"0\"",
        "'wheel[3].s': must declare dependencies=\"\" in ModelStructure/Outputs (the running "
        "motion depends on no input)",
    ]


def test_input_start_is_compared_in_interface_units(md):
    """A start of 0 in the FMU's units is interface 0 only without an offset."""
    md.unitDefinitions.append(Unit("m_datum", BaseUnit(m=1, offset=0.25)))
    _var(md, "wheel[1].uz").unit = "m_datum"
    entry = {"name": "wheel[1].uz", "unit": "m_datum", "offset": 0.25}
    assert _problems(md, {"wheel[1].uz": entry}) == [
        "'wheel[1].uz': start 0, expected start=\"0\""]
    _var(md, "wheel[1].uz").start = "-0.25"
    assert _problems(md, {"wheel[1].uz": entry}) == []


def _bridge(tmp_path, n_contacts_var: FmuVariable):
    variables = [n_contacts_var]
    vr = {"Real": 0, "Integer": 1, "Boolean": 0}
    for v in bridge_variables(1):
        start = None
        if v.causality == "input":
            start = {"Real": 0.0, "Integer": 1, "Boolean": False}[v.type]
        variables.append(FmuVariable(v.name, v.type, v.causality, v.variabilities[0], vr[v.type],
                                     start, v.unit))
        vr[v.type] += 1
    xml = model_description_xml("b", "b", "{0}", variables, lambda n: None,
                                capabilities={**CAPABILITIES,
                                              "canHandleVariableCommunicationStepSize": True})
    path = tmp_path / "bridge.xml"
    path.write_bytes(xml)
    return path


def test_bridge_slot_count_must_be_a_local_constant(tmp_path):
    """n_contacts as docs/interface.md §3 declares it gives the slot count; declared as an
    input (or not constant) it is refused rather than taken."""
    good = FmuVariable("n_contacts", "Integer", "local", "constant", 0, 1)
    assert check_fmu(_bridge(tmp_path, good), "bridge").modelName == "b"
    with pytest.raises(ConfigurationError) as info:
        check_fmu(_bridge(tmp_path, replace(good, causality="input", variability="discrete")),
                  "bridge")
    assert info.value.problems == [
        "'n_contacts': causality 'input', expected 'local'",
        "'n_contacts': variability 'discrete', expected 'constant'",
    ]


def test_the_optional_rail_velocity_along_the_track(tmp_path, md):
    """``wheel[k].vx`` (interface 1.1) may be left out, as the C vehicle does; declared, it
    is checked like any input (here a wrong unit on wheel 2, a start on wheel 3); a mapping
    entry for one the FMU lacks is a missing variable."""
    assert not any(v.name.endswith(".vx") for v in md.modelVariables)
    assert _problems(md, {"wheel[1].vx": {"name": "dvx_1"}}) == [
        "missing variable 'dvx_1' (wheel[1].vx) (input Real)"]
    variables = list(c_vehicle_variables())
    vr = max(v.value_reference for v in variables if v.type == "Real") + 1
    for k in range(1, 9):
        unit, start = {2: ("m", 0.0), 3: ("m/s", 0.5)}.get(k, ("m/s", 0.0))
        variables.append(FmuVariable(wheel_name(k, "vx"), "Real", "input", "continuous",
                                     vr + k, start, unit))
    with_vx = read_model_description(str(_write(tmp_path, variables, name="vx.xml")))
    assert _problems(with_vx) == [
        "'wheel[2].vx' (wheel[2].vx): unit 'm', expected 'm/s'",
        "'wheel[3].vx': start 0.5, expected start=\"0\""]


def _with_monitors(tmp_path, monitors, name):
    """The C vehicle's description with the monitoring outputs ``monitors`` (name, unit,
    causality) added."""
    variables = list(c_vehicle_variables())
    vr = max(v.value_reference for v in variables if v.type == "Real") + 1
    for i, (var, unit, causality) in enumerate(monitors):
        variables.append(FmuVariable(var, "Real", causality, "continuous", vr + i,
                                     0.0 if causality == "input" else None, unit))
    return read_model_description(str(_write(tmp_path, variables, name=name)))


def test_the_optional_monitoring_outputs(tmp_path, md):
    """The outputs a study records (floor accelerations, wheelset positions, §2.1) may be
    left out, as the C vehicle does; declared as outputs, each must be in the interface unit
    (none declared: taken to be in it, as the §2.1 parameters) or be mapped: a wheelset
    position in mm would otherwise be recorded as metres. A variable of another causality
    under a monitor's name is not the monitor (the study reads outputs only), unless a
    mapping names it."""
    assert not any(v.name.startswith(("floor", "wheelset")) for v in md.modelVariables)
    declared = _with_monitors(tmp_path, [
        ("wheelset[1].dy", "m", "output"), ("wheelset[2].dy", "mm", "output"),
        ("wheelset[3].dy", None, "output"), ("floor.az", "m/s2", "output"),
        ("floor[2].ay", "m/s2", "local"), ("floor[3].ay", None, "output")], "monitors.xml")
    assert _problems(declared) == [
        "'wheelset[2].dy' (wheelset[2].dy): unit 'mm', expected 'm'"]
    assert _problems(declared, {"floor[2].ay": "floor[2].ay"}) == [
        "'floor[2].ay': causality 'local', expected 'output'",
        "'wheelset[2].dy' (wheelset[2].dy): unit 'mm', expected 'm'"]
    # a conversion needs the unit it converts from
    assert _problems(declared, {"wheelset[3].dy": {"name": "wheelset[3].dy",
                                                   "scale": 1e-3}})[1] == (
        "'wheelset[3].dy' (wheelset[3].dy): scale 0.001 on a variable in the interface unit "
        "'m' (no conversion: expected 1)")
    # mapped: the millimetres converted, the names of another FMU
    vendor = _with_monitors(tmp_path, [(f"DY{w}", "mm", "output") for w in range(1, 5)]
                            + [(f"AZ{p}", "m/s2", "output") for p in range(1, 4)],
                            "vendor.xml")
    mapping = {"wheelset[{w}].dy": {"name": "DY{w}", "unit": "mm", "scale": 1e-3},
               "floor[{p}].az": "AZ{p}"}
    assert _problems(vendor, mapping) == []
    assert _problems(vendor, {**mapping, "wheelset[{w}].dy": {"name": "DY{w}", "unit": "mm"}}
                     ) == [f"'DY{w}' (wheelset[{w}].dy): scale 1 does not convert 'mm' to "
                           "'m' (expected 0.001)" for w in range(1, 5)]
    # a mapped monitor the FMU lacks is missing; one past the vehicle's wheelsets is unknown
    assert _problems(md, {"floor.ay": "AY"}) == ["missing variable 'AY' (floor.ay) (output Real)"]
    assert _problems(md, {"wheelset[5].dy": "DY5"}) == [
        "mapping entry 'wheelset[5].dy' is not a variable of this interface"]


FMI3_VEHICLE = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="v3" instantiationToken="{0}">
  <CoSimulation modelIdentifier="v3" canHandleVariableCommunicationStepSize="true"
                canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="wheel[1].Fz" valueReference="1" causality="output" variability="continuous"/>
    <Int32 name="n_contacts" valueReference="2" causality="structuralParameter"
           variability="fixed" start="8"/>
  </ModelVariables>
  <ModelStructure><Output valueReference="1"/></ModelStructure>
</fmiModelDescription>
"""


@pytest.mark.parametrize("kind", ["vehicle", "bridge"])
def test_an_fmi3_fmu_is_refused_for_its_version(tmp_path, kind):
    """FMI 3.0 names its types Float64, Int32, ...: the interface (FMI 2.0) is not checked
    variable by variable, which would report every variable's type; one problem says why."""
    path = tmp_path / "modelDescription.xml"
    path.write_text(FMI3_VEHICLE, encoding="utf-8")
    with pytest.raises(ConfigurationError) as info:
        check_fmu(path, kind)
    assert info.value.problems == ["FMI version 3.0: the contact interface is for FMI 2.0 "
                                   "co-simulation FMUs (docs/interface.md)"]
    md = read_model_description(str(path))
    assert interface_problems(md, vehicle_variables()) == info.value.problems
    # one that FMPy's schema of its version refuses says the same (FMI 1.0 here)
    old = tmp_path / "v1" / "modelDescription.xml"
    old.parent.mkdir()
    old.write_text('<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" '
                   'modelName="v1"/>', encoding="utf-8")
    with pytest.raises(ConfigurationError) as info:
        check_fmu(old.parent, kind)
    assert info.value.problems == ["FMI version 1.0: the contact interface is for FMI 2.0 "
                                   "co-simulation FMUs (docs/interface.md)"]


def test_the_parameters_a_study_sets(tmp_path):
    """The §2.1 parameters are checked when declared as parameters: fixed or tunable, a Real
    without a unit taken to be in the interface unit; one of another causality under such a
    name is the FMU's own (left alone) unless a mapping names it, and then only its
    causality is reported; ``track`` takes no unit or scale."""

    def edited(name, **changes):
        variables = [replace(v, **changes) if v.name == name else v
                     for v in c_vehicle_variables()]
        return read_model_description(str(_write(tmp_path, variables, name=f"{name}.xml")))

    assert _problems(edited("speed", variability="tunable")) == []
    assert _problems(edited("s_front0", unit=None)) == []
    assert _problems(edited("bridge_length", unit="mm")) == [
        "'bridge_length' (bridge_length): unit 'mm', expected 'm'"]
    local = edited("speed", causality="local", variability="continuous", start=None)
    assert _problems(local) == []
    assert _problems(local, {"speed": "speed"}) == [
        "'speed': causality 'local', expected 'parameter'"]
    md = read_model_description(str(_write(tmp_path, c_vehicle_variables())))
    assert _problems(md, {"track": {"name": "track", "unit": "1", "scale": 2.0}}) == [
        "'track': Integer variables take no unit, scale or offset (got unit '1', scale 2, "
        "offset 0)"]
