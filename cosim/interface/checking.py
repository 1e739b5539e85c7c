"""Checking an FMU's modelDescription against the contact interface.

Every problem is collected and reported in one :class:`cosim.errors.ConfigurationError`, so
a third party sees the whole list at once:

- a missing variable, a wrong causality, variability or type (the optional ones when
  declared: the rail's ``vx`` and ``yaw``, the monitoring outputs and the parameters a study
  sets), a vehicle input whose start value is not 0, a vehicle running-position output
  (``s``, ``v``, ``track``, ``on_bridge``) that does not declare ``dependencies=""``;
- a wrong unit, a unit that cannot be converted to the interface unit, a mapping scale or
  offset that does not convert the FMU's unit (the unit's ``BaseUnit`` ``factor`` and
  ``offset`` from the FMU's own ``UnitDefinitions``, else the built-in table; a unit known
  to neither is refused), a scale, offset or unit on a Boolean or Integer entry;
- several interface names mapped onto one FMU variable; mapping entries that name no
  variable of the interface being checked;
- missing capabilities: ``canHandleVariableCommunicationStepSize`` (the study halves a
  refused step), ``canGetAndSetFMUstate`` and ``canSerializeFMUstate``;
- an FMU of another FMI version than 2.0 (one problem, the variables unchecked: FMI 3.0
  names its types ``Float64``, ``Int32``, … and has no ``Real``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Literal

from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from cosim.errors import ConfigurationError
from cosim.interface.mapping import InterfaceMapping, VariableMap
from cosim.interface.variables import (
    UNIT_BASE,
    UNIT_FACTOR,
    InterfaceVariable,
    bridge_variables,
    vehicle_variables,
)
from cosim.master.units import UnitDefinition, conversion, declared_unit, unit_definitions

__all__ = ["check_fmu", "check_model_description", "interface_problems"]

Kind = Literal["vehicle", "bridge"]


def _builtin_unit(name: str | None) -> UnitDefinition | None:
    """The definition of one of the interface's units (:data:`UNIT_BASE`)."""
    if name is None or name not in UNIT_BASE:
        return None
    return UnitDefinition(tuple(sorted(UNIT_BASE[name].items())), UNIT_FACTOR.get(name, 1.0),
                          0.0)


def _unit_problem(expected: InterfaceVariable, entry: VariableMap, declared: str | None,
                  fmu_units: dict[str, UnitDefinition]) -> str:
    """Return a problem text for the unit, scale and offset of one Real variable, or ``""``
    when they are right."""
    label = f"{entry.fmu_name!r} ({expected.name})"
    wanted = entry.unit if entry.unit is not None else expected.unit
    if declared != wanted:
        got = f"unit {declared!r}" if declared else "no unit"
        return f"{label}: {got}, expected {wanted!r}"
    source = fmu_units.get(declared) or _builtin_unit(declared)
    target = _builtin_unit(expected.unit)  # the interface's own SI unit
    if source is None:
        return (f"{label}: unit {declared!r} has no BaseUnit in the FMU's UnitDefinitions "
                "and is not a known unit: its conversion cannot be checked")
    converting = conversion(source, target)
    if converting is None:
        return f"{label}: unit {declared!r} cannot be converted to {expected.unit!r}"
    scale, offset = converting
    if declared == expected.unit:
        where = f"on a variable in the interface unit {expected.unit!r} (no conversion: "
    else:
        where = f"does not convert {declared!r} to {expected.unit!r} ("
    if not math.isclose(entry.scale, scale, rel_tol=1e-12):
        return f"{label}: scale {entry.scale:g} {where}expected {scale:g})"
    if not math.isclose(entry.offset, offset, rel_tol=1e-12, abs_tol=1e-12 * abs(scale)):
        return f"{label}: offset {entry.offset:g} {where}expected {offset:g})"
    return ""


def _start_problem(expected: InterfaceVariable, entry: VariableMap, found, label: str) -> str:
    """A required start value (vehicle inputs: 0 in the interface unit) that is missing
    or different."""
    if expected.start is None:
        return ""
    try:
        start = float(found.start)
    except (TypeError, ValueError):
        return f"{label}: no start value, expected start=\"{expected.start:g}\""
    value = entry.to_interface(start) if expected.type == "Real" else start
    if not math.isclose(value, expected.start, abs_tol=1e-12 * (1.0 + abs(entry.offset))):
        return f"{label}: start {found.start}, expected start=\"{expected.start:g}\""
    return ""


def _version_problem(version: str) -> str:
    """A problem text for an FMU of FMI version ``version`` other than 2.0, or ``""``."""
    if version == "2.0":
        return ""
    return (f"FMI version {version}: the contact interface is for FMI 2.0 co-simulation FMUs "
            "(docs/interface.md)")


def _declared_version(path: Path) -> str | None:
    """The ``fmiVersion`` attribute of the model description of an ``.fmu`` file, an unzipped
    folder or a ``modelDescription.xml`` (read before FMPy validates the file against the
    schema of its version, which a description of another version may fail), or ``None``
    when it cannot be read (FMPy's reading then says why)."""
    try:
        if path.is_dir():
            text = (path / "modelDescription.xml").read_bytes()
        elif zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as archive:
                text = archive.read("modelDescription.xml")
        else:
            text = path.read_bytes()
        return ET.fromstring(text).get("fmiVersion")
    except (OSError, KeyError, ET.ParseError, zipfile.BadZipFile):
        return None


def _capability_problems(model_description: ModelDescription, require_rollback: bool
                         ) -> list[str]:
    cs = model_description.coSimulation
    if cs is None:
        return ["the FMU does not support co-simulation"]
    problems = []
    if not cs.canHandleVariableCommunicationStepSize:
        problems.append("canHandleVariableCommunicationStepSize is not 'true' (a refused "
                        "step is retried with smaller steps)")
    if require_rollback:
        if not cs.canGetAndSetFMUstate:
            problems.append("canGetAndSetFMUstate is not 'true' (rollback is required)")
        if not cs.canSerializeFMUstate:
            problems.append("canSerializeFMUstate is not 'true' (state serialisation is "
                            "required)")
    return problems


#: Names of the variables that only one of the two interfaces has (``ground.*`` both have)
_OWN_PREFIXES = ("wheel[", "contact[")


def _none_declared(count: int, first: str, by_name: Mapping, expected) -> str:
    """The problem of an FMU that declares none of the interface's variables, with a guess
    at the interface it does follow."""
    wanted = "vehicle" if any(v.name.startswith("wheel[") for v in expected) else "bridge"
    other, prefix = ("bridge", "contact[") if wanted == "vehicle" else ("vehicle", "wheel[")
    guess = (f"; it declares {prefix}…] variables: a {other} FMU?"
             if any(name.startswith(prefix) for name in by_name) else
             "; an FMU with names of its own needs a mapping (docs/interface.md §7)")
    return (f"declares none of the {count} variables the {wanted} interface requires "
            f"({first.removeprefix('missing variable ')}, …): not a {wanted} FMU{guess}")


def interface_problems(
    model_description: ModelDescription,
    expected: Sequence[InterfaceVariable],
    mapping: InterfaceMapping | None = None,
    require_rollback: bool = True,
) -> list[str]:
    """List every way a modelDescription departs from the interface.

    Parameters
    ----------
    model_description
        As read by :func:`fmpy.read_model_description`.
    expected
        The interface variables (:func:`vehicle_variables` or :func:`bridge_variables`).
    mapping
        Names and units of the FMU's variables; identity when ``None``.
    require_rollback
        Report a co-simulation FMU that cannot get and set its state (implicit coupling
        restores states to iterate a macro step) or cannot serialise it
        (``docs/interface.md`` §5 requires both).

    Returns
    -------
    list of str
        One line per problem; empty when the FMU conforms.
    """
    version = _version_problem(model_description.fmiVersion)
    if version:  # FMI 3 names its types otherwise: every variable would misfire
        return [version]
    mapping = mapping or InterfaceMapping()
    problems = _capability_problems(model_description, require_rollback)
    by_name = {v.name: v for v in model_description.modelVariables}
    fmu_units = unit_definitions(model_description)
    dependencies = {u.variable.name: u.dependencies for u in model_description.outputs}
    users: dict[tuple[str, int], list[str]] = {}
    known = {var.name for var in expected}
    problems += [f"mapping entry {name!r} is not a variable of this interface"
                 for name in mapping.entries if name not in known]
    missing: list[str] = []
    present = 0
    for var in expected:
        entry = mapping[var.name]
        found = by_name.get(entry.fmu_name)
        label = (
            f"{entry.fmu_name!r} ({var.name})" if entry.fmu_name != var.name else repr(var.name)
        )
        if var.type != "Real" and (entry.scale != 1.0 or entry.offset != 0.0
                                   or entry.unit is not None):
            problems.append(f"{label}: {var.type} variables take no unit, scale or offset "
                            f"(got unit {entry.unit!r}, scale {entry.scale:g}, offset "
                            f"{entry.offset:g})")
        if found is None:
            # an optional variable may be left out, unless the mapping names it
            if not var.optional or var.name in mapping.entries:
                missing.append(f"missing variable {label} ({var.causality} {var.type})")
            continue
        present += var.name.startswith(_OWN_PREFIXES)
        if (var.study_use and found.causality != var.causality
                and var.name not in mapping.entries):
            continue  # a variable of its own under the name, not the one the study uses
        users.setdefault((found.type, found.valueReference), []).append(var.name)
        causality_ok = found.causality == var.causality
        if not causality_ok:
            problems.append(f"{label}: causality {found.causality!r}, expected {var.causality!r}")
        if found.type != var.type:
            problems.append(f"{label}: type {found.type}, expected {var.type}")
            continue
        if causality_ok and found.variability not in var.variabilities:
            problems.append(f"{label}: variability {found.variability!r}, expected "
                            f"{' or '.join(map(repr, var.variabilities))}")
        unit_text = ""
        if var.type == "Real":
            declared = declared_unit(found)
            if var.study_use and declared is None and entry.unit is None:
                declared = var.unit  # taken to be in the SI unit, as docs/interface.md §2.1
            unit_text = _unit_problem(var, entry, declared, fmu_units)
            if unit_text:
                problems.append(unit_text)
        if not causality_ok:
            continue
        start_text = "" if unit_text else _start_problem(var, entry, found, label)
        if start_text:
            problems.append(start_text)
        if var.independent and dependencies.get(found.name) != []:
            problems.append(f"{label}: must declare dependencies=\"\" in "
                            "ModelStructure/Outputs (the running motion depends on no input)")
    if missing and not present and not mapping.entries:
        # none of its own variables, by the interface's names: one line, not one a variable
        # (with a mapping, the names it looked for are listed: they show a wrong template)
        problems.append(_none_declared(len(missing), missing[0], by_name, expected))
    else:
        problems += missing
    for (typ, vr), names in users.items():
        if len(names) > 1:
            fmu_names = sorted({mapping.fmu_name(n) for n in names})
            problems.append(f"{len(names)} interface variables map onto one FMU variable "
                            f"({typ} {', '.join(map(repr, fmu_names))}, valueReference "
                            f"{vr}): {', '.join(names)}")
    return problems


def check_model_description(
    model_description: ModelDescription,
    expected: Sequence[InterfaceVariable],
    mapping: InterfaceMapping | None = None,
    context: str = "",
    require_rollback: bool = True,
) -> None:
    """Raise one :class:`ConfigurationError` listing every problem, or return quietly.

    See :func:`interface_problems` for the parameters.
    """
    problems = interface_problems(model_description, expected, mapping, require_rollback)
    if problems:
        where = context or model_description.modelName or "FMU"
        raise ConfigurationError(problems, context=f"{where}: not a conforming FMU")


def check_fmu(
    path: str | Path,
    kind: Kind,
    mapping: InterfaceMapping | None = None,
    n_contacts: int | None = None,
    require_rollback: bool = True,
) -> ModelDescription:
    """Check an FMU file (or unzipped folder) against the vehicle or bridge interface.

    Parameters
    ----------
    path
        ``.fmu`` file, unzipped FMU folder or ``modelDescription.xml``.
    kind
        ``"vehicle"`` or ``"bridge"``.
    mapping
        Names and units of the FMU's variables.
    n_contacts
        For a bridge: the slot count to expect; read from the FMU's ``n_contacts``
        structural parameter when ``None``.
    require_rollback
        See :func:`interface_problems`.

    Returns
    -------
    ModelDescription
        The FMU's model description (when it conforms).

    Raises
    ------
    ConfigurationError
        Listing every problem, naming the file.
    """
    declared = _declared_version(Path(path))
    if declared is not None and (version := _version_problem(declared)):
        raise ConfigurationError([version], f"{path}: not a conforming FMU")
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises bare Exceptions for unreadable files
        raise ConfigurationError([f"cannot read the model description: {exc}"], str(path)) from exc
    if declared is None and (version := _version_problem(md.fmiVersion)):
        raise ConfigurationError([version], f"{path}: not a conforming FMU")
    if kind == "vehicle":
        expected = vehicle_variables()
    elif kind == "bridge":
        if n_contacts is None:
            n_contacts = _structural_slot_count(md, str(path))
        if n_contacts is None:
            raise ConfigurationError(["no Integer structural parameter 'n_contacts'"], str(path))
        expected = bridge_variables(n_contacts)
    else:
        raise ConfigurationError([f"unknown FMU kind {kind!r} (vehicle or bridge)"], str(path))
    check_model_description(md, expected, mapping, f"{path}", require_rollback)
    return md


def _structural_slot_count(md: ModelDescription, where: str) -> int | None:
    """The bridge's slot count from its ``n_contacts`` variable (Integer, causality local,
    variability constant, with a start value: docs/interface.md §3); ``None`` without one.

    Raises
    ------
    ConfigurationError
        If ``n_contacts`` is declared otherwise.
    """
    for v in md.modelVariables:
        if v.name != "n_contacts":
            continue
        wrong = [f"'n_contacts': {what} {got!r}, expected {want!r}" for what, got, want in (
            ("type", v.type, "Integer"), ("causality", v.causality, "local"),
            ("variability", v.variability, "constant")) if got != want]
        if v.start is None:
            wrong.append("'n_contacts': no start value (the slot count)")
        if wrong:
            raise ConfigurationError(wrong, where)
        return int(v.start)
    return None
