"""A third-party vehicle FMU that does not conform is refused with one error listing every
problem: a missing variable, a wrong causality, a wrong unit, a wrong type, a bad scale."""

from __future__ import annotations

from dataclasses import replace

import pytest

from cosim.errors import ConfigurationError
from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.interface import InterfaceMapping, check_fmu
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


@pytest.fixture(scope="module")
def mismatched_fmu(tmp_path_factory):
    path = tmp_path_factory.mktemp("mismatch") / "mismatched.fmu"
    return build_c_vehicle(path, edit_variables=_tamper)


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


def test_mapping_scale_and_type_errors_are_listed(mismatched_fmu):
    """A mapping that declares kN with the scale of N, and maps a Real onto the Integer
    track output, adds those problems to the same list."""
    mapping = InterfaceMapping.from_dict({"variables": {
        "wheel[1].Fz": {"name": "wheel[1].Fz", "unit": "kN", "scale": 1.0},
        "wheel[2].s": "wheel[2].track",
    }})
    with pytest.raises(ConfigurationError) as info:
        check_fmu(mismatched_fmu, "vehicle", mapping)
    text = str(info.value)
    assert len(info.value.problems) == 5, info.value.problems
    assert "'wheel[1].Fz' (wheel[1].Fz): unit 'N', expected 'kN'" in text
    assert "'wheel[2].track' (wheel[2].s): type Integer, expected Real" in text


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
