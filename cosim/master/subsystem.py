"""The subsystem interface the master talks to.

Legal call order (the master follows it; implementations may assume it)::

    bind(inputs, outputs)            once, before setup
    setup(start_time, stop_time)     parameters and start values are applied here
    initialize()                     leaves initialization mode; outputs valid at start_time
    expect_rollback(flag)            whether states before the current step will be restored
    loop over macro steps:
        [save_state() -> index]                      implicit schemes, at the step start
        loop over iterations:
            [restore_state(index)]                   before a re-iteration
            set_inputs()                             transfers the bound input views
            [set_input_slopes(slopes)]               only if capabilities.can_interpolate_inputs
            do_step(t, h)
            get_outputs()                            fills the bound output views
        [release_state(index)]
    terminate()

**Input convention.** Without slopes, the inputs set before ``do_step(t, h)`` are the values at
the end of the step, ``t + h``; an implicit integrator inside the subsystem uses them as
end-of-step values, an explicit one holds them over the step. With slopes (subsystems that can
interpolate inputs), the values set are those at the start of the step ``t`` and the slope is
the constant time derivative over the step, so the input is ``u(τ) = u + slope·(τ − t)`` and
reaches the end-of-step value at ``t + h`` (the FMI 2.0 meaning of
``fmi2SetRealInputDerivatives``). Outputs read after ``do_step`` are the values at ``t + h``.

**Directional derivatives.** ``output_input_jacobian()`` returns, after a ``do_step``, the
sensitivity of the end-of-step Real outputs to the end-of-step Real inputs of that step.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from cosim.master.units import UnitDefinition
from cosim.master.variables import TYPES, Variable, VariableType


@dataclass(frozen=True)
class Capabilities:
    """What a subsystem can do beyond the basic step."""

    can_get_and_set_state: bool = False
    can_interpolate_inputs: bool = False
    provides_directional_derivatives: bool = False


@dataclass
class IOBinding:
    """Variable names and the master's buffer views they are transferred through, per type.

    ``names[t]`` lists the variable names; ``values[t]`` is a contiguous 1-D view of the
    master's coupling buffer (float64 for Real, int32 otherwise) of the same length.
    """

    names: dict[VariableType, list[str]] = field(default_factory=dict)
    values: dict[VariableType, np.ndarray] = field(default_factory=dict)

    @classmethod
    def empty(cls) -> IOBinding:
        """A binding with no variable of any type."""
        return cls(
            {t: [] for t in TYPES}, {t: np.zeros(0, dtype=t.dtype) for t in TYPES}
        )


class Subsystem(ABC):
    """A unit the master steps: an FMU, an in-process model or a mock.

    Attributes
    ----------
    name
        Instance name, unique in a system.
    variables
        All connectable scalar variables by name; known right after construction (validation
        uses it).
    string_variables
        String variables by name (parameters that take a start value, never connected).
    capabilities
        A :class:`Capabilities`.
    asynchronous
        Whether ``start_advance(t, h, restore)`` and ``finish_advance()`` step it while the
        master goes on (an FMU in another process, :mod:`cosim.master.remote`); False here.
    output_call
        Name of the call that delivers the outputs, for error messages.
    unit_definitions
        The units it defines with their SI base (:mod:`cosim.master.units`), by name: the
        validation checks a connection's scale and offset against them.
    """

    name: str
    variables: Mapping[str, Variable]
    string_variables: Mapping[str, Variable] = {}
    capabilities: Capabilities = Capabilities()
    asynchronous: bool = False
    output_call: str = "get_outputs"
    unit_definitions: Mapping[str, UnitDefinition] = {}

    def __init__(self) -> None:
        self.inputs = IOBinding.empty()
        self.outputs = IOBinding.empty()
        self.rollback = False

    def bind(self, inputs: IOBinding, outputs: IOBinding) -> None:
        """Attach the master's buffer views for the connected inputs and recorded outputs."""
        self.inputs = inputs
        self.outputs = outputs

    @abstractmethod
    def setup(self, start_time: float, stop_time: float | None,
              start_values: Mapping[str, float | int | bool]) -> None:
        """Instantiate, apply parameters and start values, enter initialization."""

    @abstractmethod
    def initialize(self) -> None:
        """Leave initialization; outputs are valid at the start time after this call."""

    def start_initialize(self) -> None:
        """Leave initialization and read the outputs, or, for an asynchronous subsystem,
        start doing so while the master goes on (:meth:`finish_initialize` completes it);
        here :meth:`initialize` and :meth:`get_outputs`."""
        self.initialize()
        self.get_outputs()

    def finish_initialize(self) -> None:
        """Complete :meth:`start_initialize`: the outputs at the start time are in the
        bound views (nothing left to do here)."""
        return None

    @abstractmethod
    def set_inputs(self) -> None:
        """Transfer the current values of the bound input views to the subsystem."""

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        """Set the time derivative [unit/s] of each bound Real input over the next step."""
        raise NotImplementedError(f"{self.name} cannot interpolate inputs")

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` [s]; raise SubsystemError on failure."""

    @abstractmethod
    def get_outputs(self) -> None:
        """Write the current output values into the bound output views."""

    def expect_rollback(self, rollback: bool) -> None:
        """Tell the subsystem whether it may be restored to a state before the current step.

        Called by the scheme after ``initialize`` and, for an explicit scheme that retries
        rejected steps, again by :class:`~cosim.master.retry.RetryingStepper`; FMUs pass it
        on as ``noSetFMUStatePriorToCurrentPoint = not rollback`` in ``fmi2DoStep`` from the
        next step on (a scheme must not keep an ``advance`` bound before this call).
        """
        self.rollback = rollback

    def advance(self, t: float, h: float) -> None:
        """``set_inputs()``, ``do_step(t, h)``, ``get_outputs()`` in one call (the hot path)."""
        self.set_inputs()
        self.do_step(t, h)
        self.get_outputs()

    def save_state(self) -> int:
        """Save the full internal state; return an index for restore/release."""
        raise NotImplementedError(f"{self.name} cannot save its state")

    def restore_state(self, index: int) -> None:
        """Restore a state saved by :meth:`save_state`."""
        raise NotImplementedError(f"{self.name} cannot restore its state")

    def release_state(self, index: int) -> None:
        """Free a saved state."""
        raise NotImplementedError(f"{self.name} cannot release a state")

    def output_input_jacobian(self) -> np.ndarray:
        """Sensitivity of the bound Real outputs to the bound Real inputs, shape (n_out, n_in)."""
        raise NotImplementedError(f"{self.name} provides no directional derivatives")

    def terminate(self) -> None:
        """End the simulation and free resources; safe to call more than once."""
        return None
