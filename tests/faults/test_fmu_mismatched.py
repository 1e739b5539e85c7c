"""A third-party vehicle FMU that does not conform is refused with one error listing every
problem: a missing variable, a wrong causality, a wrong unit, a wrong type, a scale that does
not convert the FMU's unit, a unit that cannot be converted at all, missing state handling."""

from __future__ import annotations

from dataclasses import replace

import pytest
from fmpy import read_model_description

from cosim.errors import ConfigurationError
from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.interface import InterfaceMapping, check_fmu, interface_problems, vehicle_variables
from cosim.interface.connected_fmu import InterfaceFMU


def _tamper(variables):
    """Drop wheel[3].Fz, make wheel[1].uz an output, declare ground.a_up in m/s."""
    out = []
    for v in variables:
        if v.name == "wheel[3].Fz":
            continue
        if v.name == "wheel[1].uz":
            v = replace(v, causality="output", start=None)
        if v.name == "ground.a_up":
            v = replace(v, unit="m/s")
        out.append(v)
    return out


DECLARED_UNITS = {"wheel[1].Fz": "kN", "wheel[2].Fz": "kN", "wheel[4].Fz": "m",
                  "wheel[5].uz": "mm"}
"""Units the unit-checking FMU declares instead of the interface's N and m."""


def _declare_units(variables):
    """Declare the units of :data:`DECLARED_UNITS`; nothing else changes."""
    return [replace(v, unit=DECLARED_UNITS[v.name]) if v.name in DECLARED_UNITS else v
            for v in variables]


@pytest.fixture(scope="module")
def mismatched_fmu(tmp_path_factory):
    path = tmp_path_factory.mktemp("mismatch") / "mismatched.fmu"
    return build_c_vehicle(path, edit_variables=_tamper)


@pytest.fixture(scope="module")
def unit_fmu(tmp_path_factory):
    path = tmp_path_factory.mktemp("units") / "units.fmu"
    return build_c_vehicle(path, edit_variables=_declare_units)


def test_every_problem_in_one_error(mismatched_fmu):
    """check_fmu raises once, and the message names each of the three problems."""
    with pytest.raises(ConfigurationError) as info:
        check_fmu(mismatched_fmu, "vehicle")
    problems = info.value.problems
    assert len(problems) == 3, problems
    text = str(info.value)
    assert "missing variable 'wheel[3].Fz'" in text
    assert "'wheel[1].uz': causality 'output', expected 'input'" in text
    assert "'ground.a_up'" in text and "unit 'm/s', expected 'm/s2'" in text
    assert "3 problems" in text


def test_loading_the_mismatched_fmu_is_refused(mismatched_fmu):
    """The connection layer refuses the FMU before instantiating it."""
    with pytest.raises(ConfigurationError, match="3 problems"):
        InterfaceFMU(mismatched_fmu, "vehicle", "bad")


def test_mapping_unit_and_type_errors_are_listed(mismatched_fmu):
    """A mapping that says kN for a force the FMU declares in N, and maps a Real onto the
    Integer track output (which wheel[2].track then shares), adds those three problems to
    the same list (six in all)."""
    mapping = InterfaceMapping.from_dict({"variables": {
        "wheel[1].Fz": {"name": "wheel[1].Fz", "unit": "kN", "scale": 1.0},
        "wheel[2].s": "wheel[2].track",
    }})
    with pytest.raises(ConfigurationError) as info:
        check_fmu(mismatched_fmu, "vehicle", mapping)
    text = str(info.value)
    assert len(info.value.problems) == 6, info.value.problems
    assert "'wheel[1].Fz' (wheel[1].Fz): unit 'N', expected 'kN'" in text
    assert "'wheel[2].track' (wheel[2].s): type Integer, expected Real" in text
    assert ("2 interface variables map onto one FMU variable (Integer 'wheel[2].track', "
            "valueReference 2): wheel[2].s, wheel[2].track") in text


def _unit_mapping(wheel_1_scale: float) -> InterfaceMapping:
    """The mapping of the kN / m / mm FMU, with ``wheel_1_scale`` for wheel[1].Fz."""
    return InterfaceMapping.from_dict({"variables": {
        "wheel[1].Fz": {"name": "wheel[1].Fz", "unit": "kN", "scale": wheel_1_scale},
        "wheel[2].Fz": {"name": "wheel[2].Fz", "unit": "kN", "scale": 1000.0},
        "wheel[4].Fz": {"name": "wheel[4].Fz", "unit": "m"},
        "wheel[5].uz": {"name": "wheel[5].uz", "unit": "mm", "scale": 1e-3},
    }})


def test_mapping_scale_and_inconvertible_unit_errors_are_listed(unit_fmu):
    """The FMU declares wheel[1].Fz and wheel[2].Fz in kN, wheel[4].Fz in m and wheel[5].uz
    in mm, and the mapping says so. wheel[1].Fz with scale 1 does not convert kN to N
    (1000 expected); m cannot be converted to N at all; wheel[2].Fz (scale 1000) and
    wheel[5].uz (scale 0.001) are right: exactly two problems."""
    with pytest.raises(ConfigurationError) as info:
        check_fmu(unit_fmu, "vehicle", _unit_mapping(wheel_1_scale=1.0))
    assert sorted(info.value.problems) == [
        "'wheel[1].Fz' (wheel[1].Fz): scale 1 does not convert 'kN' to 'N' (expected 1000)",
        "'wheel[4].Fz' (wheel[4].Fz): unit 'm' cannot be converted to 'N'",
    ]
    with pytest.raises(ConfigurationError) as info:
        check_fmu(unit_fmu, "vehicle", _unit_mapping(wheel_1_scale=1000.0))
    assert len(info.value.problems) == 1


def test_missing_state_handling_is_listed(mismatched_fmu):
    """A model description without canSerializeFMUstate (or without canGetAndSetFMUstate)
    adds that problem to the list; require_rollback=False leaves both out."""
    md = read_model_description(str(mismatched_fmu))
    assert md.coSimulation.canSerializeFMUstate and md.coSimulation.canGetAndSetFMUstate
    md.coSimulation.canSerializeFMUstate = False
    problems = interface_problems(md, vehicle_variables())
    assert len(problems) == 4
    assert "canSerializeFMUstate is not 'true' (state serialisation is required)" in problems
    md.coSimulation.canGetAndSetFMUstate = False
    problems = interface_problems(md, vehicle_variables())
    assert len(problems) == 5
    assert "canGetAndSetFMUstate is not 'true' (rollback is required)" in problems
    assert len(interface_problems(md, vehicle_variables(), require_rollback=False)) == 3


def test_malformed_mapping_lists_every_entry():
    """Every malformed mapping entry is reported at once."""
    with pytest.raises(ConfigurationError) as info:
        InterfaceMapping.from_dict({"variables": {
            "wheel[1].Fz": {"unit": "kN"},
            "wheel[2].Fz": {"name": "F2", "scale": 0.0},
            "wheel[3].Fz": {"name": "F3", "scale": "big", "colour": 1},
        }, "extra": {}}, source="vendor.toml")
    assert len(info.value.problems) == 5, info.value.problems
    assert str(info.value).startswith("vendor.toml: 5 problems")
