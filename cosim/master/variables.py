"""Scalar variables of a subsystem: name, value reference, type, causality, unit, start."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class VariableType(StrEnum):
    """The connectable scalar types. Reals are float64, Integers and Booleans int32."""

    REAL = "Real"
    INTEGER = "Integer"
    BOOLEAN = "Boolean"
    STRING = "String"

    @property
    def dtype(self) -> type:
        """numpy dtype of the coupling buffers of this type (FMI 2 uses C int for both).

        Strings are parameters only: they have no coupling buffer."""
        if self is VariableType.STRING:
            raise TypeError("String variables cannot be connected")
        return np.float64 if self is VariableType.REAL else np.int32


TYPES: tuple[VariableType, ...] = (VariableType.REAL, VariableType.INTEGER, VariableType.BOOLEAN)
"""The connectable types in the order the master keeps its buffers (Strings are not)."""


@dataclass(frozen=True)
class Variable:
    """One scalar variable as the master sees it.

    Parameters
    ----------
    name
        Variable name as in the model description (``wheel[1].s``).
    value_reference
        FMI value reference (any unique integer for in-process subsystems).
    type
        One of :class:`VariableType`. String variables are kept apart (a subsystem's
        ``string_variables``): they can be given start values but not connected.
    causality
        FMI causality: ``input``, ``output``, ``parameter``, ``calculatedParameter``, ``local``,
        ``independent``.
    variability
        FMI variability (``continuous``, ``discrete``, ``fixed``, ``tunable``, ``constant``).
    unit
        Declared unit, ``""`` when none.
    start
        Start value, ``None`` when the variable has none.
    """

    name: str
    value_reference: int
    type: VariableType
    causality: str
    variability: str = "continuous"
    unit: str = ""
    start: float | int | bool | None = None
