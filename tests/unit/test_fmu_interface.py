"""The interface variable lists, mapping files and model-description completion."""

from __future__ import annotations

import pytest
from fmpy.model_description import read_model_description

from cosim.fmu_build.model_description import complete_model_description
from cosim.interface import InterfaceMapping, bridge_variables, vehicle_variables
from cosim.interface.mapped_connections import map_connections
from cosim.interface.mapping import VariableMap
from cosim.master.system import ConnectionSpec


def test_vehicle_variables_follow_the_contact_table():
    """8 wheels x (8 outputs + 6 inputs + the optional v_x and yaw) + 3 ground inputs + the
    optional monitors (2 x 4 floor accelerations, 4 wheelset positions) + the optional
    parameters a study sets (4), unique names, SI units, and the causalities and types of
    the docs/interface.md contact table and §2.1."""
    variables = vehicle_variables()
    by_name = {v.name: v for v in variables}
    assert len(variables) == len(by_name) == 8 * 16 + 3 + 8 + 4 + 4
    floor = [f"floor{p}.a{c}" for p in ("", "[1]", "[2]", "[3]") for c in "yz"]
    parameters = ["speed", "s_front0", "track", "bridge_length"]
    assert [v.name for v in variables if v.optional] == [
        *(f"wheel[{k}].{q}" for k in range(1, 9) for q in ("vx", "yaw")), *floor,
        *(f"wheelset[{w}].dy" for w in range(1, 5)), *parameters]
    assert [v.name for v in variables if v.study_use] == [
        *floor, *(f"wheelset[{w}].dy" for w in range(1, 5)), *parameters]
    assert {p: (by_name[p].causality, by_name[p].type, by_name[p].unit)
            for p in parameters} == {
        "speed": ("parameter", "Real", "m/s"), "s_front0": ("parameter", "Real", "m"),
        "track": ("parameter", "Integer", None), "bridge_length": ("parameter", "Real", "m")}
    assert by_name["speed"].variabilities == ("fixed", "tunable")
    for name in floor:
        assert by_name[name].causality == "output" and by_name[name].unit == "m/s2"
    assert by_name["wheelset[4].dy"].causality == "output"
    assert by_name["wheelset[4].dy"].unit == "m"
    assert by_name["wheel[2].vx"].unit == "m/s" and by_name["wheel[2].vx"].start == 0.0
    assert by_name["wheel[2].yaw"].unit == "rad" and by_name["wheel[2].yaw"].start == 0.0
    assert by_name["wheel[8].Fz"].causality == "output" and by_name["wheel[8].Fz"].unit == "N"
    assert by_name["wheel[1].track"].type == "Integer"
    assert by_name["wheel[1].on_bridge"].type == "Boolean"
    assert by_name["wheel[5].az"].causality == "input" and by_name["wheel[5].az"].unit == "m/s2"
    assert by_name["ground.a_up"].causality == "input"


def test_bridge_variables_mirror_the_vehicle_per_slot():
    """Each slot takes what a wheel outputs (on_bridge as active) and returns its inputs."""
    variables = {v.name: v for v in bridge_variables(3)}
    wheel = {v.name.split(".", 1)[1]: v for v in vehicle_variables() if v.name.startswith(
        "wheel[1].")}
    for quantity, v in wheel.items():
        slot = variables["contact[3]." + ("active" if quantity == "on_bridge" else quantity)]
        assert slot.type == v.type and slot.unit == v.unit
        assert {slot.causality, v.causality} == {"input", "output"}
    assert "contact[4].s" not in variables
    with pytest.raises(ValueError):
        bridge_variables(0)


def test_mapping_placeholders_expand_per_wheel():
    """{k} expands over the 8 wheels with wheelset {w} and side {side} of DEVELOPERS.md."""
    mapping = InterfaceMapping.from_dict({"variables": {
        "wheel[{k}].Fz": {"name": "F_{w}{side_lower}", "unit": "kN", "scale": 1000.0}}})
    assert mapping.fmu_name("wheel[1].Fz") == "F_1l"
    assert mapping.fmu_name("wheel[4].Fz") == "F_2r"
    assert mapping.fmu_name("wheel[7].Fz") == "F_4l"
    assert mapping.fmu_name("ground.a_up") == "ground.a_up"
    assert mapping["wheel[2].Fz"].to_interface(-71.1225) == pytest.approx(-71122.5)


def test_variable_map_conversions_are_inverse():
    """interface = scale * fmu + offset, and to_fmu inverts it (a Celsius-like offset)."""
    entry = VariableMap("T", "degC", scale=1.0, offset=273.15)
    assert entry.to_interface(20.0) == pytest.approx(293.15)
    assert entry.to_fmu(entry.to_interface(-3.5)) == pytest.approx(-3.5)


PYTHONFMU_XML = b"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{0}"
    variableNamingConvention="structured">
  <CoSimulation modelIdentifier="m" canGetAndSetFMUstate="false"/>
  <ModelVariables>
    <ScalarVariable name="speed" valueReference="0" causality="parameter" variability="fixed">
      <Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="wheel[1].uz" valueReference="1" causality="input"
        variability="continuous">
      <Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="wheel[1].s" valueReference="2" causality="output"
        variability="continuous">
      <Real/></ScalarVariable>
    <ScalarVariable name="wheel[1].Fz" valueReference="3" causality="output"
        variability="continuous">
      <Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="3"/><Unknown index="4"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


def test_completed_model_description_validates(tmp_path):
    """The completed description passes FMPy's own validation (units defined, Outputs and
    InitialUnknowns complete) and states the requested dependencies and capabilities."""
    xml = complete_model_description(
        PYTHONFMU_XML, {"speed": "m/s", "wheel[1].uz": "m", "wheel[1].s": "m", "wheel[1].Fz": "N"},
        lambda name: [] if name == "wheel[1].s" else None, {"canGetAndSetFMUstate": True})
    path = tmp_path / "modelDescription.xml"
    path.write_bytes(xml)
    md = read_model_description(str(path), validate=True, validate_model_structure=True)
    assert md.coSimulation.canGetAndSetFMUstate
    assert {u.variable.name for u in md.initialUnknowns} == {"wheel[1].s", "wheel[1].Fz"}
    deps = {u.variable.name: u.dependencies for u in md.outputs}
    assert deps["wheel[1].s"] == [] and deps["wheel[1].Fz"] is None
    assert next(v for v in md.modelVariables if v.name == "wheel[1].Fz").unit == "N"



def test_mapped_connections_fold_the_unit_conversion():
    """A connection from a mapped output (kN) into a mapped input (mm, with an offset)
    carries value_in = scale·value_out + offset equal to converting through SI."""
    source = InterfaceMapping.from_dict({"variables": {
        "wheel[1].Fz": {"name": "F1", "unit": "kN", "scale": 1000.0}}})
    target = InterfaceMapping.from_dict({"variables": {
        "contact[1].Fz": {"name": "load", "unit": "mm", "scale": 1e-3, "offset": 2.0}}})
    (c,) = map_connections([ConnectionSpec("veh", "wheel[1].Fz", "deck", "contact[1].Fz")],
                           {"veh": source, "deck": target})
    assert (c.source_variable, c.target_variable) == ("F1", "load")
    fmu_out = -71.1225  # kN
    si = source["wheel[1].Fz"].to_interface(fmu_out)
    assert c.scale * fmu_out + c.offset == pytest.approx(target["contact[1].Fz"].to_fmu(si))
