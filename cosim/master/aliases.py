"""FMU variables presented to the master under other names and in other units.

A third-party FMU may name a variable ``Fz_1L`` and give it in kN where the master's system
(its connections, convergence measures, observers) speaks of ``wheel[1].Fz`` in N. An
:class:`~cosim.master.fmu.FmuSubsystem` given aliases (:meth:`FmuSubsystem.present_as
<cosim.master.fmu.FmuSubsystem.present_as>`) shows the master the alias names only, and
converts every value it moves on the way:

    master value = ``scale`` · FMU value + ``offset``

for Real variables (inputs, outputs, start values, input slopes, directional derivatives);
Integer and Boolean variables are renamed only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from cosim.master.variables import Variable, VariableType

__all__ = ["Conversion", "VariableAlias", "aliased_variables"]


@dataclass(frozen=True)
class VariableAlias:
    """How the master sees one FMU variable.

    Attributes
    ----------
    fmu_name
        The variable's name in the FMU's model description.
    unit
        The unit the master's values are in (``""``: the FMU's declared unit).
    scale, offset
        master value = ``scale`` · FMU value + ``offset`` (Real variables only; 1 and 0 for
        others).
    """

    fmu_name: str
    unit: str = ""
    scale: float = 1.0
    offset: float = 0.0

    @property
    def converts(self) -> bool:
        """Whether values change on the way (scale ≠ 1 or offset ≠ 0)."""
        return self.scale != 1.0 or self.offset != 0.0


def aliased_variables(variables: Mapping[str, Variable],
                      aliases: Mapping[str, VariableAlias]) -> dict[str, Variable]:
    """The variables by the names the master uses: each alias in place of the FMU variable
    it names (value reference, type and causality of that variable; its unit and start value
    converted); the FMU's other variables under their own names, unless an alias takes the
    name.

    Raises
    ------
    ValueError
        Listing every alias that names no variable, shares its FMU variable (or its value
        reference) with another alias, converts a non-Real variable, converts without
        stating its unit, or has scale 0 or a non-numeric or non-finite scale or offset.
    """
    problems = []
    out: dict[str, Variable] = {}
    taken: dict[str, str] = {}
    references: dict[tuple[VariableType, int], str] = {}
    for name, alias in aliases.items():
        found = variables.get(alias.fmu_name)
        if found is None:
            problems.append(f"{name!r}: the FMU has no Real, Integer or Boolean variable "
                            f"{alias.fmu_name!r}")
            continue
        reference = (found.type, found.value_reference)
        other = taken.get(alias.fmu_name) or references.get(reference)
        if other is not None:
            problems.append(f"{name!r} and {other!r} both name {alias.fmu_name!r} (or a "
                            "variable of the same value reference)")
            continue
        taken[alias.fmu_name] = references[reference] = name
        try:
            scale, offset = float(alias.scale), float(alias.offset)
        except (TypeError, ValueError):
            problems.append(f"{name!r}: scale {alias.scale!r} and offset {alias.offset!r} must "
                            "be numbers")
            continue
        if not (np.isfinite(scale) and np.isfinite(offset) and scale != 0):
            problems.append(f"{name!r}: scale {alias.scale!r} and offset {alias.offset!r} must "
                            "be finite, the scale non-zero")
            continue
        if found.type is not VariableType.REAL and alias.converts:
            article = "an" if found.type is VariableType.INTEGER else "a"
            problems.append(f"{name!r}: {article} {found.type} variable cannot be scaled or "
                            "offset")
            continue
        if alias.converts and not alias.unit:
            problems.append(f"{name!r}: an alias that converts values must state the unit "
                            f"they are in (the FMU's is {found.unit or 'not given'})")
            continue
        start = found.start
        if start is not None and found.type is VariableType.REAL:
            start = scale * float(start) + offset
        out[name] = replace(found, name=name, unit=alias.unit or found.unit, start=start)
    if problems:
        raise ValueError("; ".join(problems))
    for name, variable in variables.items():
        if name not in taken and name not in out:
            out[name] = variable
    return out


class Conversion:
    """The Real values of one direction (inputs or outputs) of a subsystem with aliases:
    the master's buffer view, the buffer the FMU calls use, and their conversion.

    Parameters
    ----------
    names
        The bound Real variables (master names), in buffer order.
    aliases
        The subsystem's aliases by master name.
    master
        The master's buffer view for them.

    Attributes
    ----------
    active
        Whether any value converts; if not, ``fmu`` is ``master`` itself and the methods do
        nothing.
    fmu
        The buffer the FMI calls read or write (FMU units).
    """

    def __init__(self, names: Sequence[str], aliases: Mapping[str, VariableAlias],
                 master: np.ndarray) -> None:
        found = [aliases.get(n) for n in names]
        self.scale = np.array([1.0 if a is None else a.scale for a in found])
        self.offset = np.array([0.0 if a is None else a.offset for a in found])
        self.active = bool(np.any(self.scale != 1.0) or np.any(self.offset != 0.0))
        self.master = master
        self.fmu = np.zeros(len(names)) if self.active else master

    def to_fmu(self) -> None:
        """FMU buffer = (master − offset) / scale."""
        if self.active:
            np.subtract(self.master, self.offset, out=self.fmu)
            self.fmu /= self.scale

    def to_master(self) -> None:
        """Master buffer = scale · FMU + offset."""
        if self.active:
            np.multiply(self.fmu, self.scale, out=self.master)
            self.master += self.offset

    def rates_to_fmu(self, rates: np.ndarray) -> np.ndarray:
        """Time derivatives [master unit/s] in FMU units (the offset drops out)."""
        return rates / self.scale if self.active else rates
