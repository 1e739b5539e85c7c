"""Mapping of interface names to a third-party FMU's own names and units.

A mapping file (TOML) lets a vehicle FMU whose variables are named and scaled differently
connect unchanged. Each entry of the ``[variables]`` table maps one interface name to the
FMU's name, the unit the FMU declares and the linear conversion to the interface's SI unit::

    [variables]
    "ground.a_up" = "AccZ"                       # same unit, other name
    "wheel[{k}].Fz" = { name = "Fz_{w}{side}", unit = "kN", scale = 1000.0 }

    # interface value [SI] = scale * FMU value + offset

Keys may use one placeholder, which expands the entry: ``{k}`` for every wheel (1..8; the
FMU name may then use ``{k}``, ``{w}`` (wheelset 1..4), ``{side}`` (``L``/``R``) and
``{side_lower}`` (``l``/``r``)), ``{w}`` for every wheelset (1..4, in ``wheelset[{w}].dy``;
the FMU name may use ``{w}``) or ``{p}`` for every floor point (1..3, in ``floor[{p}].ay``;
the FMU name may use ``{p}``). Interface names without an entry keep their own name and unit.
Keys must be interface names (of a vehicle or a bridge), and entries have only the keys
``name``, ``unit``, ``scale`` and ``offset``: anything else is reported as malformed.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import ConfigurationError
from cosim.interface.variables import (
    FLOOR_POINTS,
    WHEELS_PER_VEHICLE,
    InterfaceVariable,
    is_interface_name,
)
from cosim.master.aliases import VariableAlias

__all__ = ["InterfaceMapping", "VariableMap"]

_ENTRY_KEYS = {"name", "unit", "scale", "offset"}


@dataclass(frozen=True)
class VariableMap:
    """How one interface variable appears in the FMU.

    Attributes
    ----------
    fmu_name
        The FMU's variable name.
    unit
        The unit the FMU declares for it; ``None`` means the interface unit.
    scale, offset
        interface value [SI] = ``scale`` * FMU value + ``offset``.
    """

    fmu_name: str
    unit: str | None = None
    scale: float = 1.0
    offset: float = 0.0

    def to_interface(self, fmu_value: float) -> float:
        """Convert a value read from the FMU to the interface unit."""
        return self.scale * fmu_value + self.offset

    def to_fmu(self, value: float) -> float:
        """Convert an interface value to the FMU's unit (the inverse of ``to_interface``)."""
        return (value - self.offset) / self.scale


@dataclass(frozen=True)
class InterfaceMapping:
    """Interface name -> :class:`VariableMap`; names without an entry map to themselves.

    Attributes
    ----------
    entries
        Explicit entries by interface name (placeholders already expanded).
    source
        Where the mapping came from (file name), for error messages.
    """

    entries: Mapping[str, VariableMap] = field(default_factory=dict)
    source: str = ""

    def __getitem__(self, interface_name: str) -> VariableMap:
        return self.entries.get(interface_name, VariableMap(interface_name))

    def fmu_name(self, interface_name: str) -> str:
        """Return the FMU's name of an interface variable."""
        return self[interface_name].fmu_name

    def aliases(self, variables: Iterable[InterfaceVariable]) -> dict[str, VariableAlias]:
        """The master's aliases (:mod:`cosim.master.aliases`) for an FMU with this mapping:
        each mapped variable among ``variables`` (the interface's), by interface name, in
        the interface unit. Unmapped variables need none: the FMU uses their names."""
        return {v.name: VariableAlias(e.fmu_name, v.unit or "", e.scale, e.offset)
                for v in variables if (e := self.entries.get(v.name)) is not None}

    @classmethod
    def load(cls, path: str | Path) -> InterfaceMapping:
        """Read a mapping file.

        Raises
        ------
        ConfigurationError
            Listing every malformed entry, naming the file.
        """
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ConfigurationError([str(exc)], context=str(path)) from exc
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "mapping") -> InterfaceMapping:
        """Build a mapping from the parsed TOML document (see the module docstring).

        Raises
        ------
        ConfigurationError
            Listing every malformed entry.
        """
        problems: list[str] = []
        unknown = set(data) - {"variables", "description"}
        problems += [f"unknown table [{key}]" for key in sorted(unknown)]
        table = data.get("variables", {})
        if not isinstance(table, Mapping):
            raise ConfigurationError(["[variables] must be a table"], context=source)
        entries: dict[str, VariableMap] = {}
        for key, value in table.items():
            entry = _parse_entry(key, value, problems)
            if entry is None:
                continue
            expanded = _expand(key, entry, problems)
            for name, mapped in expanded:
                if name in entries:
                    problems.append(f"{name!r} is mapped twice")
                entries[name] = mapped
        if problems:
            raise ConfigurationError(problems, context=source)
        return cls(entries, source)


def _parse_entry(key: str, value: Any, problems: list[str]) -> VariableMap | None:
    if isinstance(value, str):
        return VariableMap(value)
    if not isinstance(value, Mapping):
        problems.append(f"{key!r}: expected a name or a table, got {type(value).__name__}")
        return None
    extra = set(value) - _ENTRY_KEYS
    if extra:
        problems.append(f"{key!r}: unknown keys {sorted(extra)}")
    name = value.get("name")
    if not isinstance(name, str) or not name:
        problems.append(f"{key!r}: 'name' (the FMU's variable name) is required")
        return None
    unit = value.get("unit")
    if unit is not None and not isinstance(unit, str):
        problems.append(f"{key!r}: 'unit' must be a string")
        unit = None
    numbers = {}
    for item, default in (("scale", 1.0), ("offset", 0.0)):
        number = value.get(item, default)
        if isinstance(number, bool) or not isinstance(number, int | float):
            problems.append(f"{key!r}: {item!r} must be a number, got {number!r}")
            number = default
        numbers[item] = float(number)
    if numbers["scale"] == 0.0 or not math.isfinite(numbers["scale"]):
        problems.append(f"{key!r}: 'scale' must be finite and non-zero")
        return None
    return VariableMap(name, unit, numbers["scale"], numbers["offset"])


_KEY_FIELDS: dict[str, tuple[int, tuple[str, ...]]] = {
    "k": (WHEELS_PER_VEHICLE, ("k", "w", "side", "side_lower")),
    "w": (WHEELS_PER_VEHICLE // 2, ("w",)),
    "p": (FLOOR_POINTS, ("p",)),
}
"""Per key placeholder: how many entries it expands to (1..n) and the FMU-name fields."""

_FIELDS = tuple(dict.fromkeys(f for _, fields in _KEY_FIELDS.values() for f in fields))
"""Every placeholder an FMU name may use (each with its key's placeholder only)."""

_INDEXED = {"k": ("wheel", "contact"), "w": ("wheelset",), "p": ("floor",)}
"""The variable groups whose index each key placeholder stands for (``{k}``: the wheels of a
vehicle and the contact slots of a bridge alike)."""


def _fields(placeholder: str, i: int) -> dict[str, int | str]:
    if placeholder != "k":
        return {placeholder: i}
    side = "L" if i % 2 else "R"
    return {"k": i, "w": (i + 1) // 2, "side": side, "side_lower": side.lower()}


def _expand(key: str, entry: VariableMap, problems: list[str]) -> list[tuple[str, VariableMap]]:
    """The entries of ``key`` (one per wheel, wheelset or floor point for a key with
    ``{k}``, ``{w}`` or ``{p}``); a malformed key or FMU name adds a problem naming the
    entry and gives none."""
    placeholders = [p for p in _KEY_FIELDS if f"{{{p}}}" in key]
    if len(placeholders) > 1:
        problems.append(f"{key!r}: one placeholder per key, got "
                        f"{', '.join('{' + p + '}' for p in placeholders)}")
        return []
    if not placeholders:
        if not is_interface_name(key):
            problems.append(f"{key!r} is not an interface variable name")
            return []
        used = [f"{{{f}}}" for f in _FIELDS if f"{{{f}}}" in entry.fmu_name]
        if used:
            problems.append(f"{key!r}: FMU name {entry.fmu_name!r} uses {', '.join(used)} but "
                            "the key has no {k}, {w} or {p}")
            return []
        return [(key, entry)]
    placeholder = placeholders[0]
    count, allowed = _KEY_FIELDS[placeholder]
    out = []
    for i in range(1, count + 1):
        fields = _fields(placeholder, i)
        try:
            name = entry.fmu_name.format(**fields)
        except (KeyError, IndexError, ValueError, AttributeError, TypeError) as exc:
            problems.append(f"{key!r}: malformed FMU name {entry.fmu_name!r} ({_why(exc)}; "
                            f"placeholders: {', '.join('{' + f + '}' for f in allowed)})")
            return []
        interface_name = key.replace(f"{{{placeholder}}}", str(i))
        if not is_interface_name(interface_name):
            problems.append(f"{key!r} is not an interface variable name (with "
                            f"{{{placeholder}}} = {i}: {interface_name!r})")
            return []
        out.append((interface_name, VariableMap(name, entry.unit, entry.scale, entry.offset)))
    groups = [f"{group}[{{{placeholder}}}]" for group in _INDEXED[placeholder]]
    if not any(g in key for g in groups):
        problems.append(f"{key!r}: {{{placeholder}}} stands for the index of "
                        f"{' or '.join(groups)}")
        return []
    return out


def _why(exc: Exception) -> str:
    if isinstance(exc, KeyError):
        return f"unknown placeholder {{{exc.args[0]}}}"
    if isinstance(exc, IndexError):
        return "positional placeholder {} or {0}"
    return str(exc)
