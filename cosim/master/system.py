"""System description: components (FMUs), their start values and the connections between them.

A description is data: frozen dataclasses built by the TOML and SSP readers
(:mod:`cosim.master.toml_format`, :mod:`cosim.master.ssp_format`) or directly in code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class ComponentSpec:
    """One subsystem instance.

    Parameters
    ----------
    name
        Instance name, unique in the system.
    source
        Path of the ``.fmu`` file (absolute, or relative to the description's folder).
    start_values
        Parameter and start values by variable name, applied before initialization.
    """

    name: str
    source: Path
    start_values: dict[str, float | int | bool] = field(default_factory=dict)


@dataclass(frozen=True)
class ConnectionSpec:
    """``target = scale · source + offset``, from an output to an input.

    ``scale`` and ``offset`` apply to Real variables only (they must be 1 and 0 otherwise).
    ``automatic_units``: the description expects the ends' units to be converted before the
    transformation (SSP's default); the master converts none, so such a connection between
    different units is refused.
    """

    source_component: str
    source_variable: str
    target_component: str
    target_variable: str
    scale: float = 1.0
    offset: float = 0.0
    automatic_units: bool = False

    @property
    def source(self) -> str:
        """``instance.variable`` of the source."""
        return f"{self.source_component}.{self.source_variable}"

    @property
    def target(self) -> str:
        """``instance.variable`` of the target."""
        return f"{self.target_component}.{self.target_variable}"


@dataclass(frozen=True)
class SystemDescription:
    """Components and connections of a coupled system."""

    name: str
    components: tuple[ComponentSpec, ...]
    connections: tuple[ConnectionSpec, ...]

    def component(self, name: str) -> ComponentSpec:
        """The component called ``name`` (KeyError if there is none)."""
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(name)


def split_reference(reference: str) -> tuple[str, str]:
    """Split ``instance.variable`` at the first dot (variable names may contain dots)."""
    instance, dot, variable = reference.partition(".")
    if not dot or not instance or not variable:
        raise ValueError(f"{reference!r} is not of the form instance.variable")
    return instance, variable
