"""Malformed mapping files: every bad entry is one line of the documented ConfigurationError
naming it, never a raw KeyError/IndexError/ValueError; keys must be interface names and
entries may only carry name, unit, scale and offset."""

from __future__ import annotations

import pytest

from cosim.errors import ConfigurationError
from cosim.interface import InterfaceMapping
from cosim.interface.mapping import VariableMap

PLACEHOLDERS = "placeholders: {k}, {w}, {side}, {side_lower}"


@pytest.mark.parametrize(("name", "why"), [
    ("F{x}", "unknown placeholder {x}"),
    ("F{0}", "positional placeholder {} or {0}"),
    ("F{}", "positional placeholder {} or {0}"),
    ("F{", "Single '{' encountered in format string"),
    ("F}", "Single '}' encountered in format string"),
])
def test_malformed_fmu_names_are_configuration_errors(name, why):
    with pytest.raises(ConfigurationError) as info:
        InterfaceMapping.from_dict({"variables": {"wheel[{k}].Fz": name}}, source="v.toml")
    assert info.value.problems == [
        f"'wheel[{{k}}].Fz': malformed FMU name {name!r} ({why}; {PLACEHOLDERS})"]
    assert info.value.context == "v.toml"


def test_placeholders_need_a_wheel_key():
    """{w} in the FMU name of an entry without {k} would be taken literally."""
    with pytest.raises(ConfigurationError) as info:
        InterfaceMapping.from_dict({"variables": {"ground.a_up": "Acc_{w}"}})
    assert info.value.problems == [
        "'ground.a_up': FMU name 'Acc_{w}' uses {w} but the key has no {k}, {w} or {p}"]


@pytest.mark.parametrize("key", ["whee[{k}].Fzz", "wheel[{k}].Fzz", "wheel[1].Fzz",
                                 "wheel[0].Fz", "ground.a_z", "wheel[{k}]{x}.Fz", "Fz"])
def test_keys_that_are_not_interface_names_are_refused(key):
    with pytest.raises(ConfigurationError) as info:
        InterfaceMapping.from_dict({"variables": {key: "X_{k}" if "{k}" in key else "X"}})
    (problem,) = info.value.problems
    assert problem.startswith(f"{key!r} is not an interface variable name"), problem


def test_unknown_entry_keys_are_refused():
    """A table entry with a key other than name/unit/scale/offset is refused, even when
    the entry is otherwise valid."""
    with pytest.raises(ConfigurationError) as info:
        InterfaceMapping.from_dict({"variables": {
            "wheel[{k}].Fz": {"name": "F{k}", "unit": "kN", "scale": 1000.0, "factor": 1e3}}})
    assert info.value.problems == ["'wheel[{k}].Fz': unknown keys ['factor']"]


def test_every_malformed_entry_is_listed_at_once(tmp_path):
    """Through a file: four bad entries, one error naming the file and each entry; the
    valid entries (vehicle and bridge names) are not reported."""
    path = tmp_path / "vendor.toml"
    path.write_text('[variables]\n'
                    '"wheel[{k}].Fz" = "F{x}"\n'
                    '"wheel[{k}].Fx" = "F{0}"\n'
                    '"whee[{k}].Fy" = "Fy{k}"\n'
                    '"wheel[{k}].uz" = { name = "uz_{w}{side}", color = "red" }\n'
                    '"wheel[{k}].az" = "az_{w}{side_lower}"\n'
                    '"contact[3].Fz" = "load3"\n')
    with pytest.raises(ConfigurationError) as info:
        InterfaceMapping.load(path)
    assert str(info.value).startswith(f"{path}: 4 problems")
    assert [p.split(":")[0] for p in info.value.problems] == [
        "'wheel[{k}].Fz'", "'wheel[{k}].Fx'", "'whee[{k}].Fy' is not an interface variable "
        "name (with {k} = 1", "'wheel[{k}].uz'"]


def test_valid_mapping_still_expands():
    mapping = InterfaceMapping.from_dict({"variables": {
        "wheel[{k}].Fz": {"name": "Fz_{w}{side}", "unit": "kN", "scale": 1000.0},
        "contact[{k}].uz": "u{k}", "deck_mid.uz": "mid"}})
    assert mapping.fmu_name("wheel[8].Fz") == "Fz_4R"
    assert mapping.fmu_name("contact[5].uz") == "u5"
    assert mapping.fmu_name("deck_mid.uz") == "mid"


def test_wheelset_and_floor_point_keys_expand():
    """``{w}`` expands a key over the four wheelsets and ``{p}`` over the three floor
    points, each with its own field in the FMU name; each placeholder stands only for its
    own index (``{k}`` for a wheel's or a contact slot's)."""
    mapping = InterfaceMapping.from_dict({"variables": {
        "wheelset[{w}].dy": {"name": "dy_{w}", "unit": "mm", "scale": 1e-3},
        "floor[{p}].az": "acc_z_{p}"}})
    assert sorted(mapping.entries) == [*(f"floor[{p}].az" for p in (1, 2, 3)),
                                       *(f"wheelset[{w}].dy" for w in (1, 2, 3, 4))]
    assert mapping["wheelset[3].dy"] == VariableMap("dy_3", "mm", 1e-3)
    assert mapping.fmu_name("floor[2].az") == "acc_z_2"
    for key, name, problem in (
            ("wheel[{w}].Fz", "F{w}", "'wheel[{w}].Fz': {w} stands for the index of "
                                      "wheelset[{w}]"),
            ("wheelset[{k}].dy", "D{k}", "'wheelset[{k}].dy': {k} stands for the index of "
                                         "wheel[{k}] or contact[{k}]"),
            ("floor[{p}].a{k}", "A", "'floor[{p}].a{k}': one placeholder per key, got {k}, "
                                     "{p}"),
            ("wheelset[{w}].dy", "dy_{k}", "'wheelset[{w}].dy': malformed FMU name 'dy_{k}' "
                                           "(unknown placeholder {k}; placeholders: {w})")):
        with pytest.raises(ConfigurationError) as info:
            InterfaceMapping.from_dict({"variables": {key: name}})
        assert info.value.problems == [problem]


def test_mapped_monitors_become_aliases_in_si_units():
    """What a study presents to the master for a mapped vehicle (``VehicleFmu.aliases``): a
    wheelset position in mm under the FMU's name becomes ``wheelset[w].dy`` in m, a floor
    acceleration under another name keeps its unit; unmapped monitors need no alias."""
    from cosim.interface import vehicle_variables
    from cosim.master.aliases import VariableAlias

    mapping = InterfaceMapping.from_dict({"variables": {
        "wheelset[{w}].dy": {"name": "DY{w}", "unit": "mm", "scale": 1e-3},
        "floor[{p}].az": "AZ{p}"}})
    aliases = mapping.aliases(vehicle_variables())
    assert aliases["wheelset[2].dy"] == VariableAlias("DY2", "m", 1e-3, 0.0)
    assert aliases["floor[3].az"] == VariableAlias("AZ3", "m/s2", 1.0, 0.0)
    assert "floor.az" not in aliases and len(aliases) == 7


def test_the_parameters_a_study_sets_map_by_name_and_unit():
    """The parameters of docs/interface.md §2.1 are mapping keys: ``s_front0`` in mm
    becomes an alias in m, ``track`` an Integer renamed only; a placeholder on them, or a
    parameter outside §2.1, is refused."""
    from cosim.interface import vehicle_variables
    from cosim.master.aliases import VariableAlias

    mapping = InterfaceMapping.from_dict({"variables": {
        "s_front0": {"name": "S0", "unit": "mm", "scale": 1e-3}, "track": "TrackNo"}})
    aliases = mapping.aliases(vehicle_variables())
    assert aliases == {"s_front0": VariableAlias("S0", "m", 1e-3, 0.0),
                       "track": VariableAlias("TrackNo", "", 1.0, 0.0)}
    for key, problem in (("friction", "'friction' is not an interface variable name"),
                         ("speed{k}", "'speed{k}' is not an interface variable name (with "
                                      "{k} = 1: 'speed1')")):
        with pytest.raises(ConfigurationError) as info:
            InterfaceMapping.from_dict({"variables": {key: "X"}})
        assert info.value.problems == [problem]
