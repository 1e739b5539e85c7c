"""A Python object as a subsystem, with the same step semantics as an FMU.

The wrapped object (a *process model*) provides

``variables``
    a sequence of :class:`~cosim.master.variables.Variable`;
``setup(start_time, start_values)``
    apply parameters and start values (a mapping name → value);
``do_step(t, h, inputs, slopes)``
    advance from ``t`` to ``t + h`` [s]; ``inputs`` maps input names to values (end-of-step
    values, or start-of-step values when ``slopes`` — a mapping name → d/dt — is not ``None``);
``outputs()``
    a mapping of output names to their current values;

and optionally ``initialize()``, ``get_state() / set_state(state)`` (rollback; the adapter
deep-copies) and ``output_input_jacobian(outputs, inputs)`` (an ndarray). Physics models keep
their state as values, so :func:`copy.deepcopy` is a faithful save.

An exception inside the model's ``do_step`` stops the run as a
:class:`~cosim.errors.SubsystemError` naming the instance, ``do_step`` and the step's start
time, with the exception chained; a model that wants its step retried with a smaller one
raises :class:`~cosim.master.rejection.StepRejectedError` (as fmi2Discard does for FMUs).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np

from cosim.errors import CosimError, SubsystemError
from cosim.master.subsystem import Capabilities, Subsystem
from cosim.master.variables import TYPES, VariableType


class InProcessSubsystem(Subsystem):
    """Adapter from a process model (see module docstring) to :class:`Subsystem`."""

    def __init__(self, model: Any, name: str) -> None:
        super().__init__()
        self.model = model
        self.name = name
        self.variables = {v.name: v for v in model.variables}
        self.capabilities = Capabilities(
            can_get_and_set_state=hasattr(model, "get_state") and hasattr(model, "set_state"),
            can_interpolate_inputs=bool(getattr(model, "can_interpolate_inputs", False)),
            provides_directional_derivatives=hasattr(model, "output_input_jacobian"),
        )
        self._states: dict[int, Any] = {}
        self._next = 0
        self._slopes: dict[str, float] | None = None

    def setup(self, start_time: float, stop_time: float | None,
              start_values: Mapping[str, float | int | bool]) -> None:
        self.model.setup(start_time, dict(start_values))

    def initialize(self) -> None:
        if hasattr(self.model, "initialize"):
            self.model.initialize()

    def set_inputs(self) -> None:
        self._inputs = {}
        for t in TYPES:
            for name, value in zip(self.inputs.names[t], self.inputs.values[t], strict=True):
                self._inputs[name] = float(value) if t is VariableType.REAL else int(value)
        self._slopes = None

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        names = self.inputs.names[VariableType.REAL]
        self._slopes = {n: float(s) for n, s in zip(names, slopes, strict=True)}

    def do_step(self, t: float, h: float) -> None:
        try:
            self.model.do_step(t, h, self._inputs, self._slopes)
        except CosimError:
            raise
        except Exception as exc:  # name the instance and the time of the failed step
            raise SubsystemError(self.name, "do_step", t,
                                 f"{type(exc).__name__}: {exc}") from exc

    def get_outputs(self) -> None:
        values = self.model.outputs()
        for t in TYPES:
            view = self.outputs.values[t]
            for k, name in enumerate(self.outputs.names[t]):
                view[k] = values[name]

    def save_state(self) -> int:
        index = self._next
        self._next += 1
        self._states[index] = copy.deepcopy(self.model.get_state())
        return index

    def restore_state(self, index: int) -> None:
        self.model.set_state(copy.deepcopy(self._states[index]))

    def release_state(self, index: int) -> None:
        del self._states[index]

    def output_input_jacobian(self) -> np.ndarray:
        return np.asarray(self.model.output_input_jacobian(
            self.outputs.names[VariableType.REAL], self.inputs.names[VariableType.REAL]))
