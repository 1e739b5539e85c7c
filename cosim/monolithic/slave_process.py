"""A pythonfmu slave class run in-process as a master subsystem, without an FMU archive.

The bridge and vehicle FMUs are thin pythonfmu slaves over the physics packages. Running the
very slave classes in this process (through :class:`~cosim.master.inprocess.InProcessSubsystem`)
couples exactly the code the FMUs run, minus the FMI transport, which keeps co-simulations
fast enough for comparison runs. A ground-motion source subsystem feeds the ground inputs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cosim.errors import SubsystemError
from cosim.master.variables import Variable, VariableType

__all__ = ["GroundMotionSource", "SlaveProcess"]

_TYPES = {"Real": VariableType.REAL, "Integer": VariableType.INTEGER,
          "Boolean": VariableType.BOOLEAN}


class SlaveProcess:
    """Process model (see :mod:`cosim.master.inprocess`) over a pythonfmu ``Fmi2Slave``.

    Parameters
    ----------
    slave
        A slave instance (e.g. ``CosimVehicle(instance_name="v1")``), not yet initialised.
    """

    def __init__(self, slave: Any) -> None:
        self.slave = slave
        self._vars = {v.name: v for v in slave.vars.values() if type(v).__name__ in _TYPES}
        self.variables = [
            Variable(v.name, v.value_reference, _TYPES[type(v).__name__], v.causality.name,
                     v.variability.name if v.variability is not None else "continuous")
            for v in self._vars.values()]
        self._outputs = [v for v in self._vars.values() if v.causality.name == "output"]

    def setup(self, start_time: float, start_values: Mapping[str, Any]) -> None:
        """Apply parameter and start values (before initialisation)."""
        for name, value in start_values.items():
            variable = self._vars.get(name)
            if variable is not None and variable.setter is not None:
                variable.setter(value)
            else:  # String parameters, which the master does not represent
                setattr(self.slave, name, value)

    def initialize(self) -> None:
        """Build the slave's model (``exit_initialization_mode``)."""
        self.slave.exit_initialization_mode()
        if getattr(self.slave, "_failure", ""):
            raise SubsystemError(self.slave.instance_name, "exit_initialization_mode", 0.0,
                                 self.slave._failure)

    def do_step(self, t: float, h: float, inputs: Mapping[str, float],
                slopes: Mapping[str, float] | None) -> None:
        """Set the end-of-step inputs and step the slave from ``t`` over ``h`` [s]."""
        del slopes  # the slaves do not interpolate inputs
        for name, value in inputs.items():
            self._vars[name].setter(value)
        if not self.slave.do_step(t, h):
            raise SubsystemError(self.slave.instance_name, "do_step", t)

    def outputs(self) -> dict[str, float]:
        """Current output values by name."""
        return {v.name: v.getter() for v in self._outputs}

    def get_state(self) -> Any:
        """The slave's own FMU state (a deep copy of its physics state and buffers)."""
        return self.slave._get_fmu_state()

    def set_state(self, state: Any) -> None:
        """Restore a state taken by :meth:`get_state`."""
        self.slave._set_fmu_state(state)


GROUND_OUTPUTS = ("ground.a_east", "ground.a_north", "ground.a_up")


class GroundMotionSource:
    """Process model without inputs whose outputs are the ground acceleration (east, north,
    up) [m/s²] at the end of the last step (at the start time before any step)."""

    def __init__(self, ground_acc: Callable[[float], NDArray]) -> None:
        self.ground_acc = ground_acc
        self.variables = [Variable(n, i, VariableType.REAL, "output", unit="m/s2")
                          for i, n in enumerate(GROUND_OUTPUTS)]
        self._t = 0.0

    def setup(self, start_time: float, start_values: Mapping[str, Any]) -> None:
        self._t = float(start_time)

    def do_step(self, t: float, h: float, inputs: Mapping[str, float],
                slopes: Mapping[str, float] | None) -> None:
        self._t = t + h

    def outputs(self) -> dict[str, float]:
        values = np.asarray(self.ground_acc(self._t), dtype=float)
        return dict(zip(GROUND_OUTPUTS, (float(x) for x in values), strict=True))

    def get_state(self) -> float:
        return self._t

    def set_state(self, state: float) -> None:
        self._t = float(state)
