"""Coupling schemes: explicit and implicit, Jacobi (parallel) and Gauss–Seidel (serial).

Every scheme advances all subsystems from ``t_n`` to ``t_{n+1} = t_n + H`` and leaves the
coupled outputs at ``t_{n+1}`` in the system's output buffer. Inputs follow the project
convention (end-of-step values; see :mod:`cosim.master.subsystem`).

- Explicit Jacobi: every subsystem gets inputs from the outputs extrapolated to ``t_{n+1}``
  (order 0: the outputs at ``t_n``, held).
- Explicit Gauss–Seidel: subsystems in order; inputs from subsystems already stepped are
  their fresh outputs at ``t_{n+1}``, others are extrapolated.
- Every scheme checks that all Real outputs it receives are finite, once per transfer
  (:mod:`cosim.master.finiteness`).
- Implicit Jacobi / Gauss–Seidel (:mod:`cosim.master.implicit`): every subsystem's state is
  saved at ``t_n``; the step is iterated from the predictor (extrapolated outputs) and every
  re-iteration restores the states first, until the convergence measures hold. The
  acceleration works on the vector of connected Real inputs; Integer and Boolean inputs follow
  the latest outputs and must stop changing for convergence.

Use :func:`make_scheme` or the classes; every scheme holds its ordering, extrapolation order
and interpolation choice and is bound to a system by ``initialize``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import ConfigurationError
from cosim.master.coupling import CoupledSystem, SweepInputs, gauss_seidel_order
from cosim.master.extrapolation import OutputHistory
from cosim.master.finiteness import output_screen
from cosim.master.stepping import SubsystemStepper
from cosim.master.variables import VariableType

REAL = VariableType.REAL
POLICIES = ("raise", "warn", "accept")
"""Non-convergence policies of the implicit schemes."""


@dataclass(slots=True)
class StepDiagnostics:
    """What happened in one macro step.

    ``outcome`` is ``explicit``, ``converged``, or for a step that did not converge the
    policy applied: ``warned`` or ``accepted``. ``residuals`` holds the final value of each
    convergence measure; ``seconds`` the wall time spent in each subsystem [s]. A step a
    subsystem rejected and that was retried in smaller pieces (:mod:`cosim.master.retry`)
    lists each rejected attempt in ``retries`` as ``(start time [s], step size [s],
    instance)`` and counts its accepted pieces in ``substeps``; the other fields then sum
    (iterations, seconds) or take the worst (residuals, converged, outcome) over the pieces.
    """

    step: int
    time: float
    iterations: int = 1
    residuals: list[float] = field(default_factory=list)
    converged: bool = True
    outcome: str = "explicit"
    seconds: list[float] = field(default_factory=list)
    retries: list[tuple[float, float, str]] = field(default_factory=list)
    substeps: int = 1


class Scheme:
    """Base class. ``initialize`` once after the subsystems are initialized; ``step`` per step."""

    name = "scheme"
    implicit = False

    def __init__(self, order: Sequence[str] | None = None, extrapolation: int = 0,
                 interpolate_inputs: bool = False) -> None:
        self.order_names = list(order) if order is not None else None
        self.extrapolation = extrapolation
        self.interpolate_inputs = interpolate_inputs

    def initialize(self, system: CoupledSystem) -> None:
        """Bind to ``system`` (outputs at the start time are in its buffers).

        A given order must name every instance exactly once: unknown, missing and repeated
        names are refused together with a :class:`ConfigurationError`.
        """
        self.system = system
        names = [s.name for s in system.subsystems]
        if self.order_names is not None:
            order = self.order_names
            unknown = [n for n in order if n not in system.index]
            missing = [n for n in names if n not in order]
            repeated = [n for k, n in enumerate(order) if order.index(n) == k
                        and order.count(n) > 1]
            if unknown or missing or repeated:
                raise ConfigurationError(
                    [f"unknown instance {n!r} in the order" for n in unknown]
                    + [f"instance {n!r} missing from the order" for n in missing]
                    + [f"instance {n!r} appears {order.count(n)} times in the order"
                       for n in repeated], "scheme")
        for sub in system.subsystems:
            sub.expect_rollback(self.implicit)
        self.stepper = SubsystemStepper(system, self.interpolate_inputs)
        self.history = OutputHistory(self.extrapolation)
        self.history.push(system.outputs[REAL])
        self._check_outputs = output_screen(system)
        """``(time, order=None)``: stop with a NonFiniteOutputError on NaN or inf outputs."""

    def _predictor(self) -> np.ndarray:
        return self.system.coupled_inputs(self.history.extrapolate())

    def _start(self) -> None:
        self.stepper.reset_timers()
        if self.stepper.any_interpolating:
            self.stepper.start_inputs[:] = self.system.coupled_inputs()

    def step(self, n: int, t: float, h: float) -> StepDiagnostics:
        """Advance all subsystems from ``t`` over ``h``; ``n`` is the step index."""
        raise NotImplementedError


class ExplicitJacobi(Scheme):
    """All subsystems in parallel with extrapolated (order 0: held) inputs."""

    name = "jacobi"

    def initialize(self, system: CoupledSystem) -> None:
        super().initialize(system)
        sys = self.system
        self._plain = (self.extrapolation == 0 and not self.stepper.any_interpolating
                       and np.all(sys.scale == 1.0) and np.all(sys.offset == 0.0))
        self._order = range(len(sys.subsystems))

    def step(self, n: int, t: float, h: float) -> StepDiagnostics:
        sys, stepper = self.system, self.stepper
        self._start()
        u = sys.inputs[REAL]
        if self._plain:
            sys.outputs[REAL].take(sys.source[REAL], out=u)
        else:
            u[:] = self._predictor()
        sys.transfer_discrete()
        if stepper.any_interpolating:
            for i in self._order:
                stepper.advance(i, t, h)
        else:
            stepper.advance_all(self._order, t, h)
        self._check_outputs(t + h)
        if not self._plain:
            self.history.push(sys.outputs[REAL])
        return StepDiagnostics(n, t + h, seconds=list(stepper.seconds))


class ExplicitGaussSeidel(Scheme):
    """Subsystems in sequence (given order, else from the connection graph)."""

    name = "gauss-seidel"

    def initialize(self, system: CoupledSystem) -> None:
        super().initialize(system)
        names = self.order_names or gauss_seidel_order(
            [s.name for s in system.subsystems], system.connections)
        self.order = [system.index[n] for n in names]
        # every input takes the latest output of its source (all of them forward)
        every = np.ones(system.n_coupled, dtype=bool)
        self._sweep = [SweepInputs(system, block, every) for block in system.blocks]

    def step(self, n: int, t: float, h: float) -> StepDiagnostics:
        sys, stepper = self.system, self.stepper
        self._start()
        y = sys.outputs[REAL]
        y[:] = self.history.extrapolate()
        for i in self.order:
            self._sweep[i].apply()
            stepper.advance(i, t, h)
        self._check_outputs(t + h, self.order)
        self.history.push(y)
        return StepDiagnostics(n, t + h, seconds=list(stepper.seconds))


def make_scheme(scheme: str = "jacobi", implicit: bool = False, **options) -> Scheme:
    """Build a scheme from the CLI vocabulary: ``jacobi`` or ``gauss-seidel``, implicit or not."""
    if scheme not in ("jacobi", "gauss-seidel"):
        raise ConfigurationError([f"unknown scheme {scheme!r} (jacobi or gauss-seidel)"],
                                 "scheme")
    if implicit:
        from cosim.master.implicit import ImplicitScheme

        return ImplicitScheme(gauss_seidel=scheme == "gauss-seidel", **options)
    cls = ExplicitJacobi if scheme == "jacobi" else ExplicitGaussSeidel
    return cls(**options)
