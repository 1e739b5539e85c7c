"""The units an FMU defines (``UnitDefinitions`` with a ``BaseUnit``), and the linear map a
connection needs between two of them.

FMI 2.0 §2.2.2: a value v in a unit with base-unit factor f and offset o is f·v + o in the
SI base units of its exponents. A connection ``target = scale · source + offset`` from a
unit (f₁, o₁) to one of the same exponents (f₂, o₂) converts when scale = f₁/f₂ and
offset = (o₁ − o₂)/f₂.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["UnitDefinition", "conversion", "converts", "declared_unit", "unit_definitions"]

_BASE_NAMES = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitDefinition(NamedTuple):
    """A unit's SI base-unit exponents (name, exponent pairs, sorted), factor and offset."""

    exponents: tuple[tuple[str, int], ...]
    factor: float
    offset: float


def declared_unit(variable) -> str | None:
    """The unit an FMPy model variable declares, itself or through its declared type
    (``None``: none)."""
    if variable.unit is not None:
        return variable.unit
    if variable.declaredType is not None:
        return variable.declaredType.unit
    return None


def unit_definitions(model_description) -> dict[str, UnitDefinition]:
    """The units of an FMPy model description that have a ``BaseUnit``, by name."""
    out = {}
    for unit in getattr(model_description, "unitDefinitions", None) or ():
        base = unit.baseUnit
        if base is None:
            continue
        exponents = tuple(sorted((name, int(getattr(base, name, 0) or 0))
                                 for name in _BASE_NAMES if getattr(base, name, 0)))
        out[unit.name] = UnitDefinition(exponents, float(base.factor), float(base.offset))
    return out


def conversion(source: UnitDefinition, target: UnitDefinition) -> tuple[float, float] | None:
    """``(scale, offset)`` taking a value in ``source`` to ``target``, or None when they are
    units of different quantities (other exponents)."""
    if source.exponents != target.exponents or not target.factor:
        return None
    return source.factor / target.factor, (source.offset - target.offset) / target.factor


def converts(scale: float, offset: float, wanted: tuple[float, float]) -> bool:
    """Whether ``(scale, offset)`` is the conversion ``wanted`` to 1e-9 (the offset relative
    to the larger of its size and 1)."""
    want_scale, want_offset = wanted
    return (math.isclose(scale, want_scale, rel_tol=1e-9)
            and abs(offset - want_offset) <= 1e-9 * max(1.0, abs(want_offset)))
