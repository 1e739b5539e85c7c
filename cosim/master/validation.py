"""Check a coupled system before any subsystem is stepped; report every problem at once."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from cosim.errors import ConfigurationError
from cosim.master.subsystem import Subsystem
from cosim.master.system import ConnectionSpec
from cosim.master.variables import VariableType

_SETTABLE = ("parameter", "input")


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
        if src.unit and dst.unit and src.unit != dst.unit and conn.scale == 1.0:
            problems.append(f"connection {conn.source} -> {conn.target}: unit mismatch "
                            f"({src.unit!r} -> {dst.unit!r}; give a scale to convert)")
    return problems


def validate_system(subsystems: Sequence[Subsystem], connections: Sequence[ConnectionSpec],
                    start_values: Mapping[str, Mapping[str, object]],
                    context: str = "system") -> None:
    """Raise one :class:`ConfigurationError` listing every problem of the coupled system.

    Checked: duplicate instance names; connections to unknown components or variables, from
    a non-output or to a non-input, between different types, with scale/offset on non-Real
    variables, between different declared units (unless a scale converts them); inputs
    connected more than once; start values for unknown or non-settable variables; inputs that
    are neither connected nor have a start value.
    """
    problems: list[str] = []
    by_name: dict[str, Subsystem] = {}
    for sub in subsystems:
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
            elif variable.type is VariableType.STRING and not isinstance(values[var], str):
                problems.append(f"{comp}.{var}: a String needs a string start value")
            elif variable.causality not in _SETTABLE:
                problems.append(f"{comp}.{var}: a {variable.causality} cannot be given a "
                                "start value")
    for sub in subsystems:
        given = start_values.get(sub.name, {})
        for variable in sub.variables.values():
            ref = f"{sub.name}.{variable.name}"
            if (variable.causality == "input" and ref not in fed and variable.start is None
                    and variable.name not in given):
                problems.append(f"input {ref} is not connected and has no start value")
    if problems:
        raise ConfigurationError(problems, context)
