"""System validation and loading: every problem reported at once, TOML and SSD readers."""

from __future__ import annotations

import re

import pytest

from cosim.errors import ConfigurationError
from cosim.master.coupling import CoupledSystem
from cosim.master.fmu import FmuSubsystem
from cosim.master.mock import LinearMockSubsystem
from cosim.master.ssp_format import load_ssd, write_ssd
from cosim.master.system import ComponentSpec, ConnectionSpec, SystemDescription
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.toml_format import load_toml_system
from cosim.master.validation import validate_system


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def test_all_problems_are_listed_in_one_error(fmu):
    """Unknown variable, causality, type and unit mismatches, double connection, scale on an
    Integer, bad start value and an unconnected input without start: seven problems at once."""
    a, b = FmuSubsystem(fmu, "a"), FmuSubsystem(fmu, "b")
    connections = [
        ConnectionSpec("a", "nope", "b", "u"),            # unknown variable
        ConnectionSpec("a", "x", "b", "x"),               # target is an output
        ConnectionSpec("a", "counter", "b", "f_in"),      # Integer -> Real
        ConnectionSpec("a", "v", "b", "u"),               # m/s -> m (and u connected twice)
        ConnectionSpec("a", "tag_out", "b", "tag_in", scale=2.0),  # scale on an Integer
    ]
    with pytest.raises(ConfigurationError) as info:
        CoupledSystem([a, b], connections, {"a": {"x": 1.0}})
    text = str(info.value)
    for fragment in ("has no variable 'nope'", "b.x is output, not input", "type mismatch",
                     "unit mismatch", "connected twice", "scale/offset apply to Real",
                     "a.x: a output cannot be given a start value"):
        assert fragment in text
    assert len(info.value.problems) == 7


def test_unconnected_input_without_start_value_is_reported():
    """An in-process subsystem whose input has no start value and no connection."""
    from cosim.master.mock import LinearMockSubsystem
    from cosim.master.variables import Variable, VariableType

    sub = LinearMockSubsystem("m", [[0.0]], [[1.0]], [[1.0]], [[0.0]], [0.0], ["u"], ["y"])
    sub.variables["u"] = Variable("u", 0, VariableType.REAL, "input", start=None)
    with pytest.raises(ConfigurationError, match=r"m\.u is not connected and has no start value"):
        CoupledSystem([sub], [])


def test_toml_and_ssd_describe_the_same_system(tmp_path, fmu):
    """write_ssd of a TOML-loaded system reads back to the same description."""
    (tmp_path / "sys.toml").write_text(f"""
name = "pair"
[[component]]
name = "left"
fmu = "{fmu}"
[component.start]
x0 = 1.0
method = 1
flag_in = true
[[component]]
name = "right"
fmu = "{fmu}"
[[connection]]
from = "left.x"
to = "right.u"
scale = 2.0
offset = 0.5
""")
    from_toml = load_toml_system(tmp_path / "sys.toml")
    write_ssd(from_toml, tmp_path / "sys.ssd")
    from_ssd = load_ssd(tmp_path / "sys.ssd")
    assert from_ssd.connections == from_toml.connections
    assert [c.start_values for c in from_ssd.components] == [
        {"x0": 1.0, "method": 1, "flag_in": True}, {}]
    assert [c.source.resolve() for c in from_ssd.components] == [fmu.resolve()] * 2


def test_toml_reader_reports_every_bad_entry(tmp_path):
    """Unknown top-level key, missing 'fmu', bad 'from', unknown connection key: four."""
    (tmp_path / "bad.toml").write_text("""
colour = "red"
[[component]]
name = "a"
[[connection]]
from = "a"
to = "b.u"
speed = 3
""")
    with pytest.raises(ConfigurationError) as info:
        load_toml_system(tmp_path / "bad.toml")
    assert len(info.value.problems) == 4


def test_description_roundtrip_keeps_types(tmp_path):
    """Booleans, Integers and Reals survive an SSD round trip with their Python types."""
    description = SystemDescription("s", (ComponentSpec("c", tmp_path / "c.fmu",
                                                        {"b": False, "i": 3, "r": 0.25}),), ())
    write_ssd(description, tmp_path / "s.ssd")
    values = load_ssd(tmp_path / "s.ssd").components[0].start_values
    assert values == {"b": False, "i": 3, "r": 0.25}
    assert [type(v) for v in values.values()] == [bool, int, float]


def test_start_values_of_the_wrong_type_are_listed(fmu):
    """A non-integral Integer (2.7, would run as 2), a bool for an Integer, a non-bool
    Boolean (5 and "false", would be passed as 5 and true), a bool and a string for a Real:
    each is refused, naming the variable and the value, in the one error."""
    a = FmuSubsystem(fmu, "a")
    bad = {"n_substeps": 2.7, "method": True, "flag_in": 5, "x0": True, "v0": "0.5"}
    with pytest.raises(ConfigurationError) as info:
        CoupledSystem([a], [], {"a": {**bad, "u": 0.0, "f_in": 0.0}})
    assert sorted(info.value.problems) == sorted([
        "a.n_substeps: an Integer needs an integer as start value, not 2.7",
        "a.method: an Integer needs an integer as start value, not True",
        "a.flag_in: a Boolean needs true or false as start value, not 5",
        "a.x0: a Real needs a number as start value, not True",
        "a.v0: a Real needs a number as start value, not '0.5'",
    ])
    with pytest.raises(ConfigurationError, match="not 'false'"):
        CoupledSystem([FmuSubsystem(fmu, "b")], [], {"b": {"flag_in": "false"}})
    # an fmi2Integer is a C int: 2**31 would reach the FMU as -2**31
    with pytest.raises(ConfigurationError) as info:
        CoupledSystem([FmuSubsystem(fmu, "c")], [],
                      {"c": {"n_substeps": 2**31, "method": -2.0**31 - 1, "u": 0.0,
                             "f_in": 0.0}})
    assert sorted(info.value.problems) == [
        "c.method: an Integer needs an integer from -2147483648 to 2147483647 as start "
        "value, not -2147483649.0",
        "c.n_substeps: an Integer needs an integer from -2147483648 to 2147483647 as start "
        "value, not 2147483648"]
    CoupledSystem([FmuSubsystem(fmu, "d")], [],
                  {"d": {"n_substeps": 2**31 - 1, "method": -2**31, "u": 0.0, "f_in": 0.0}})


def test_start_values_of_the_right_type_are_accepted(fmu):
    """Integral floats for an Integer, ints and numpy floats for a Real, numpy bools for a
    Boolean pass."""
    import numpy as np

    CoupledSystem([FmuSubsystem(fmu, "a")], [],
                  {"a": {"n_substeps": 4.0, "method": np.int64(1), "x0": 1, "v0": np.float64(0.5),
                         "flag_in": np.bool_(True)}})


def _with_units(name: str, unit: str, definitions: dict) -> LinearMockSubsystem:
    """A static gain whose input u and output y are in ``unit``, with ``definitions``."""
    from dataclasses import replace

    sub = LinearMockSubsystem(name, [[-1.0]], [[0.0]], [[0.0]], [[1.0]], [0.0], ["u"], ["y"])
    sub.variables = {k: replace(v, unit=unit) for k, v in sub.variables.items()}
    sub.unit_definitions = definitions
    return sub


def test_a_connection_between_units_must_convert_them():
    """m → mm, with mm defined by the target FMU only (m without a BaseUnit at the source):
    scale 1000 passes; 0.001 (the inverse) and no scale are refused with the conversion the
    definitions give (0.001 had been accepted: the check asked only for a scale ≠ 1); °C → K
    takes the offset; m → N are different quantities; an SSP connection that wants its units
    converted automatically is refused (this master converts none)."""
    from cosim.master.units import UnitDefinition

    m, mm = UnitDefinition((("m", 1),), 1.0, 0.0), UnitDefinition((("m", 1),), 1e-3, 0.0)
    kelvin, celsius = (UnitDefinition((("K", 1),), 1.0, 0.0),
                       UnitDefinition((("K", 1),), 1.0, 273.15))
    newton = UnitDefinition((("kg", 1), ("m", 1), ("s", -2)), 1.0, 0.0)

    def check(src_unit, dst_unit, definitions, **connection):
        a = _with_units("a", src_unit, {})
        b = _with_units("b", dst_unit, definitions)
        validate_system([a, b], [ConnectionSpec("a", "y", "b", "u", **connection)], {})

    check("m", "mm", {"m": m, "mm": mm}, scale=1000.0)
    check("degC", "K", {"degC": celsius, "K": kelvin}, offset=273.15)
    for connection, reason in (({"scale": 0.001}, "scale 0.001 and offset 0 do not convert "
                                "them (the units' definitions give scale 1000, offset 0)"),
                               ({}, "do not convert them"),
                               ({"scale": 1000.0, "automatic_units": True},
                                "suppressUnitConversion")):
        with pytest.raises(ConfigurationError, match=re.escape(reason)):
            check("m", "mm", {"m": m, "mm": mm}, **connection)
    with pytest.raises(ConfigurationError, match="units of different quantities"):
        check("m", "N", {"m": m, "N": newton}, scale=2.0)
    with pytest.raises(ConfigurationError, match="give a scale"):  # nothing defined
        check("m", "mm", {})
    check("m", "mm", {}, scale=1000.0)


def test_instance_names_must_be_usable_in_variable_names():
    """A dotted or empty instance name is refused (``veh.1`` had failed with a KeyError, or
    misread its connections' components)."""
    for name in ("veh.1", ""):
        sub = LinearMockSubsystem(name, [[-1.0]], [[0.0]], [[0.0]], [[1.0]], [0.0], ["u"],
                                  ["y"])
        with pytest.raises(ConfigurationError, match=r"must be non-empty and without '\.'"):
            validate_system([sub], [], {name: {"u": 0.0}})


_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="s">
 <ssd:System name="s">{system}
  <ssd:Elements>
   <ssd:Component name="left" source="m.fmu">
    <ssd:ParameterBindings><ssd:ParameterBinding{prefix}><ssd:ParameterValues>
     <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
      <ssv:Parameter name="x0"><ssv:Real value="1.0"{unit}/></ssv:Parameter>
      <ssv:Parameter name="method"><ssv:String value="modal"/></ssv:Parameter>
     </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues>{mapping}</ssd:ParameterBinding></ssd:ParameterBindings>
   </ssd:Component>
   <ssd:Component name="right" source="m.fmu"/>
  </ssd:Elements>
  <ssd:Connections>
   <ssd:Connection startElement="left" startConnector="x" endElement="right"
     endConnector="u"{suppress}><ssd:ConnectionGeometry pointsX="1" pointsY="2"/>
     <ssc:LinearTransformation factor="2.0" offset="0.5"/></ssd:Connection>
  </ssd:Connections>
 </ssd:System>
</ssd:SystemStructureDescription>
"""


def _ssd(tmp_path, **parts):
    fields = {"system": "", "prefix": "", "unit": "", "mapping": "", "suppress": "", **parts}
    path = tmp_path / "s.ssd"
    path.write_text(_SSD.format(**fields), encoding="utf-8")
    return path


def test_ssd_features_that_would_change_the_results_are_refused(tmp_path):
    """A unit on a parameter value, a parameter mapping, a binding prefix and bindings on the
    system were ignored (x0 = 1000 "mm" had set 1000 m); each is now refused with its
    place. Layout (ConnectionGeometry) is accepted, String parameters are read, and
    ``suppressUnitConversion`` tells the master whether SSP wanted the units converted."""
    plain = load_ssd(_ssd(tmp_path))
    assert plain.components[0].start_values == {"x0": 1.0, "method": "modal"}
    assert plain.connections == (ConnectionSpec("left", "x", "right", "u", 2.0, 0.5,
                                                automatic_units=True),)
    suppressed = load_ssd(_ssd(tmp_path, suppress=' suppressUnitConversion="true"'))
    assert not suppressed.connections[0].automatic_units
    for parts, reason in (
            ({"unit": ' unit="mm"'}, "a value with a unit ('mm') is not converted"),
            ({"mapping": "<ssd:ParameterMapping/>"}, "parameter mappings are not supported"),
            ({"prefix": ' prefix="a."'}, "prefix is not supported"),
            ({"system": "<ssd:ParameterBindings/>"}, "bindings of the ssd:System")):
        with pytest.raises(ConfigurationError, match=re.escape(reason)):
            load_ssd(_ssd(tmp_path, **parts))


def test_a_malformed_toml_system_lists_its_problems(tmp_path):
    """Values of the wrong kind are problems of the file with their place (they had been
    tracebacks: a string scale, a number as a component, a start value that is no table,
    an FMU path that is a number, a connection list of numbers, a file that is not
    UTF-8)."""
    path = tmp_path / "bad.toml"
    path.write_text('name = 3\n[[component]]\nname = "a"\nfmu = 2\n[[component]]\n'
                    'name = "b"\nfmu = "b.fmu"\nstart = 3\n[[connection]]\nfrom = "a.x"\n'
                    'to = "b.u"\nscale = "abc"\n', encoding="utf-8")
    with pytest.raises(ConfigurationError) as info:
        load_toml_system(path)
    assert info.value.problems == ["name: expected a string",
                                   "component[0]: 'fmu' must be a string",
                                   "component[1]: 'start' must be a table",
                                   "connection[0]: scale must be a number"]
    path.write_text("component = 5\nconnection = [1]\n", encoding="utf-8")
    with pytest.raises(ConfigurationError) as info:
        load_toml_system(path)
    assert info.value.problems == ["component: expected [[component]] tables",
                                   "connection: expected [[connection]] tables"]
    path.write_bytes(b"\xff[[component]]\n")
    with pytest.raises(ConfigurationError, match="can't decode byte 0xff"):
        load_toml_system(path)
