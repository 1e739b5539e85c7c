"""Check a coupled system before any subsystem is stepped; report every problem at once."""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence

import numpy as np

from cosim.errors import ConfigurationError
from cosim.master.subsystem import Subsystem
from cosim.master.system import ConnectionSpec
from cosim.master.units import conversion, converts
from cosim.master.variables import VariableType

_SETTABLE = ("parameter", "input")

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
"""The range of an FMI Integer (a C int)."""


def _start_type_problem(ref: str, kind: VariableType, value: object) -> str | None:
    """Why ``value`` cannot be the start value of the ``kind`` variable ``ref``, or None.

    A Real takes a number (not a bool or a string), an Integer an integral number in the
    32-bit range of ``fmi2Integer`` (2 or 2.0, not 2.7, a bool or 2**31, which the C call
    would wrap to −2**31), a Boolean a bool (not 0, 1 or "false").
    """
    if kind is VariableType.STRING:
        ok, needs = isinstance(value, str), "a string"
    elif kind is VariableType.BOOLEAN:
        ok, needs = isinstance(value, (bool, np.bool_)), "true or false"
    elif isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        ok, needs = False, "a number" if kind is VariableType.REAL else "an integer"
    elif kind is VariableType.INTEGER:
        ok = isinstance(value, numbers.Integral) or float(value).is_integer()
        needs = "an integer"
        if ok and not INT32_MIN <= int(value) <= INT32_MAX:
            ok, needs = False, f"an integer from {INT32_MIN} to {INT32_MAX}"
    else:
        ok, needs = True, ""
    if ok:
        return None
    article = "an" if kind is VariableType.INTEGER else "a"
    return f"{ref}: {article} {kind.value} needs {needs} as start value, not {value!r}"


def _check_connection(conn: ConnectionSpec, by_name: Mapping[str, Subsystem]) -> list[str]:
    problems = []
    ends = []
    for comp, var, role, causality in (
        (conn.source_component, conn.source_variable, "source", "output"),
        (conn.target_component, conn.target_variable, "target", "input"),
    ):
        sub = by_name.get(comp)
        if sub is None:
            problems.append(f"connection {conn.source} -> {conn.target}: unknown {role} "
                            f"component {comp!r}")
            continue
        variable = sub.variables.get(var)
        if variable is None:
            problems.append(f"connection {conn.source} -> {conn.target}: {comp} has no "
                            f"variable {var!r}")
            continue
        if variable.causality != causality:
            problems.append(f"connection {conn.source} -> {conn.target}: {comp}.{var} is "
                            f"{variable.causality}, not {causality}")
        ends.append(variable)
    if len(ends) == 2:
        src, dst = ends
        if src.type is not dst.type:
            problems.append(f"connection {conn.source} -> {conn.target}: type mismatch "
                            f"({src.type.value} -> {dst.type.value})")
        elif src.type is not VariableType.REAL and (conn.scale != 1.0 or conn.offset != 0.0):
            problems.append(f"connection {conn.source} -> {conn.target}: scale/offset apply "
                            f"to Real variables only")
        if src.unit and dst.unit and src.unit != dst.unit:
            problems += _unit_problems(conn, src.unit, dst.unit,
                                       by_name[conn.source_component],
                                       by_name[conn.target_component])
    return problems


def _unit_problems(conn: ConnectionSpec, source_unit: str, target_unit: str,
                   source: Subsystem, target: Subsystem) -> list[str]:
    """A connection between two different units: refused when the description wants them
    converted automatically (SSP), checked against the FMUs' unit definitions where both
    give one (the scale and offset must be the conversion), else it must at least give a
    transformation."""
    what = (f"connection {conn.source} -> {conn.target}: units {source_unit!r} -> "
            f"{target_unit!r}")
    if conn.automatic_units:
        return [f"{what}: SSP converts between units before a transformation, which this "
                "master does not; set suppressUnitConversion=\"true\" and give the whole "
                "conversion as its ssc:LinearTransformation"]
    # a unit defined by either FMU, its own first (unit names are shared: FMI 2.0 §2.2.2)
    ends = (source.unit_definitions.get(source_unit) or target.unit_definitions.get(source_unit),
            target.unit_definitions.get(target_unit) or source.unit_definitions.get(target_unit))
    if None not in ends:
        wanted = conversion(*ends)
        if wanted is None:
            return [f"{what} are units of different quantities"]
        if not converts(conn.scale, conn.offset, wanted):
            return [f"{what}: scale {conn.scale:g} and offset {conn.offset:g} do not convert "
                    f"them (the units' definitions give scale {wanted[0]:.12g}, offset "
                    f"{wanted[1]:.12g})"]
        return []
    if conn.scale == 1.0 and conn.offset == 0.0:
        return [f"{what}: unit mismatch; give a scale (and offset) to convert"]
    return []


def validate_system(subsystems: Sequence[Subsystem], connections: Sequence[ConnectionSpec],
                    start_values: Mapping[str, Mapping[str, object]],
                    context: str = "system") -> None:
    """Raise one :class:`ConfigurationError` listing every problem of the coupled system.

    Checked: empty, dotted or duplicate instance names; connections to unknown components
    or variables, from a non-output or to a non-input, between different types, with
    scale/offset on non-Real variables, between different declared units unless the scale
    and offset are their conversion (:func:`_unit_problems`); inputs connected more than
    once; start values for unknown or non-settable variables or of the wrong type (a bool
    or string for a Real, a non-integral number or one beyond 32 bits for an Integer,
    anything but a bool for a Boolean, a non-string for a String); inputs that are neither
    connected nor have a start value.
    """
    problems: list[str] = []
    by_name: dict[str, Subsystem] = {}
    for sub in subsystems:
        if not sub.name or "." in sub.name:
            problems.append(f"instance name {sub.name!r}: must be non-empty and without '.' "
                            "(variables are named instance.variable)")
        if sub.name in by_name:
            problems.append(f"duplicate instance name {sub.name!r}")
        by_name[sub.name] = sub
    fed: dict[str, str] = {}
    for conn in connections:
        problems += _check_connection(conn, by_name)
        if conn.target in fed:
            problems.append(f"input {conn.target} is connected twice (from {fed[conn.target]} "
                            f"and {conn.source})")
        fed[conn.target] = conn.source
    for comp, values in start_values.items():
        sub = by_name.get(comp)
        if sub is None:
            problems.append(f"start values for unknown component {comp!r}")
            continue
        for var in values:
            variable = sub.variables.get(var) or sub.string_variables.get(var)
            if variable is None:
                problems.append(f"{comp}: start value for unknown variable {var!r}")
            elif variable.causality not in _SETTABLE:
                problems.append(f"{comp}.{var}: a {variable.causality} cannot be given a "
                                "start value")
            elif (problem := _start_type_problem(f"{comp}.{var}", variable.type,
                                                  values[var])) is not None:
                problems.append(problem)
    for sub in subsystems:
        given = start_values.get(sub.name, {})
        for variable in sub.variables.values():
            ref = f"{sub.name}.{variable.name}"
            if (variable.causality == "input" and ref not in fed and variable.start is None
                    and variable.name not in given):
                problems.append(f"input {ref} is not connected and has no start value")
    if problems:
        raise ConfigurationError(problems, context)
