"""Checking an FMU's modelDescription against the contact interface.

Every problem is collected (missing variable, wrong causality, wrong type, wrong or
inconvertible unit or scale, missing state handling: ``canGetAndSetFMUstate`` or
``canSerializeFMUstate`` not true) and reported in one
:class:`cosim.errors.ConfigurationError`, so a third party sees the whole list at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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

__all__ = ["check_fmu", "check_model_description", "interface_problems"]

Kind = Literal["vehicle", "bridge"]


def _declared_unit(variable) -> str | None:
    if variable.unit is not None:
        return variable.unit
    if variable.declaredType is not None:
        return variable.declaredType.unit
    return None


def _unit_problem(expected: InterfaceVariable, entry: VariableMap, declared: str | None) -> str:
    """Return a problem text for the unit of one variable, or ``""`` when it is right."""
    wanted = entry.unit if entry.unit is not None else expected.unit
    if declared != wanted:
        got = f"unit {declared!r}" if declared else "no unit"
        return f"{entry.fmu_name!r} ({expected.name}): {got}, expected {wanted!r}"
    if entry.unit is None or entry.unit == expected.unit:
        return ""
    base_from, base_to = UNIT_BASE.get(entry.unit), UNIT_BASE.get(expected.unit or "")
    if base_from is None or base_to is None:
        return ""
    if base_from != base_to:
        return (
            f"{entry.fmu_name!r} ({expected.name}): unit {entry.unit!r} cannot be converted "
            f"to {expected.unit!r}"
        )
    factor = UNIT_FACTOR.get(entry.unit, 1.0) / UNIT_FACTOR.get(expected.unit or "", 1.0)
    if not math.isclose(entry.scale, factor, rel_tol=1e-12):
        return (
            f"{entry.fmu_name!r} ({expected.name}): scale {entry.scale:g} does not convert "
            f"{entry.unit!r} to {expected.unit!r} (expected {factor:g})"
        )
    return ""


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
    mapping = mapping or InterfaceMapping()
    problems: list[str] = []
    cs = model_description.coSimulation
    if cs is None:
        problems.append("the FMU does not support co-simulation")
    elif require_rollback:
        if not cs.canGetAndSetFMUstate:
            problems.append("canGetAndSetFMUstate is not 'true' (rollback is required)")
        if not cs.canSerializeFMUstate:
            problems.append("canSerializeFMUstate is not 'true' (state serialisation is "
                            "required)")
    by_name = {v.name: v for v in model_description.modelVariables}
    for var in expected:
        entry = mapping[var.name]
        found = by_name.get(entry.fmu_name)
        label = (
            f"{entry.fmu_name!r} ({var.name})" if entry.fmu_name != var.name else repr(var.name)
        )
        if found is None:
            problems.append(f"missing variable {label} ({var.causality} {var.type})")
            continue
        if found.causality != var.causality:
            problems.append(f"{label}: causality {found.causality!r}, expected {var.causality!r}")
        if found.type != var.type:
            problems.append(f"{label}: type {found.type}, expected {var.type}")
        elif var.type == "Real":
            text = _unit_problem(var, entry, _declared_unit(found))
            if text:
                problems.append(text)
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
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises bare Exceptions for unreadable files
        raise ConfigurationError([f"cannot read the model description: {exc}"], str(path)) from exc
    if kind == "vehicle":
        expected = vehicle_variables()
    elif kind == "bridge":
        if n_contacts is None:
            n_contacts = _structural_slot_count(md)
        if n_contacts is None:
            raise ConfigurationError(["no Integer structural parameter 'n_contacts'"], str(path))
        expected = bridge_variables(n_contacts)
    else:
        raise ConfigurationError([f"unknown FMU kind {kind!r} (vehicle or bridge)"], str(path))
    check_model_description(md, expected, mapping, f"{path}", require_rollback)
    return md


def _structural_slot_count(md: ModelDescription) -> int | None:
    for v in md.modelVariables:
        if v.name == "n_contacts" and v.type == "Integer" and v.start is not None:
            return int(v.start)
    return None
