"""An execution: one coupled system, one scheme, a list of observers, on an integer time grid."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

from cosim.errors import ConfigurationError
from cosim.interrupts import DeferredInterrupt
from cosim.master.coupling import CoupledSystem
from cosim.master.finiteness import check_finite_outputs
from cosim.master.observers import Observer
from cosim.master.retry import DiscardRetry
from cosim.master.schemes import Scheme

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunSummary:
    """Start time, step size and number of macro steps of a completed run."""

    start_time: float
    step_size: float
    n_steps: int

    @property
    def stop_time(self) -> float:
        """``t0 + n·H`` [s]."""
        return self.start_time + self.n_steps * self.step_size


def step_count(start_time: float, stop_time: float, step_size: float) -> int:
    """Number of macro steps ``n`` with ``t0 + n·H = stop`` (to 1e-9 relative); else an error."""
    problems = []
    if not step_size > 0:
        problems.append(f"step size {step_size} must be positive")
    if not stop_time > start_time:
        problems.append(f"stop time {stop_time} must be after start time {start_time}")
    if problems:
        raise ConfigurationError(problems, "time grid")
    n = round((stop_time - start_time) / step_size)
    if n < 1 or abs(start_time + n * step_size - stop_time) > 1e-9 * max(1.0, abs(stop_time)):
        raise ConfigurationError(
            [f"(stop − start) = {stop_time - start_time} s is not a multiple of the step "
             f"{step_size} s"], "time grid")
    return n


class Execution:
    """Runs ``system`` with ``scheme`` and tells ``observers``.

    Time is ``t_k = t0 + k·H``. Subsystems are set up and initialized by :meth:`run` (the
    asynchronous ones' initialisation started first, so that it runs beside the others',
    :meth:`~cosim.master.subsystem.Subsystem.start_initialize`) and terminated at its end,
    also when a subsystem fails; observers are then told the error, so
    recorders can mark their files. Ctrl-C is taken before the next macro step
    (:class:`~cosim.interrupts.DeferredInterrupt`: an interrupt raised inside a Python FMU
    would become an FMI error status), as a :class:`KeyboardInterrupt` from :meth:`run`.
    Every Real output received is checked to be finite (:mod:`cosim.master.finiteness`).

    Parameters
    ----------
    system, scheme, observers
        What to run, how, and who is told.
    discard
        How to handle a step a subsystem rejects (fmi2Discard): a
        :class:`~cosim.master.retry.DiscardRetry` retries it with smaller steps; None (the
        default) stops the run with the subsystem's error.
    """

    def __init__(self, system: CoupledSystem, scheme: Scheme,
                 observers: Sequence[Observer] = (), discard: DiscardRetry | None = None
                 ) -> None:
        self.system = system
        self.scheme = scheme
        self.observers = list(observers)
        self.discard = discard

    def run(self, stop_time: float, step_size: float, start_time: float = 0.0) -> RunSummary:
        """Simulate from ``start_time`` to ``stop_time`` [s] with macro step ``step_size`` [s]."""
        n_steps = step_count(start_time, stop_time, step_size)
        with DeferredInterrupt() as interrupt:
            return self._run(n_steps, stop_time, step_size, start_time, interrupt)

    def _run(self, n_steps: int, stop_time: float, step_size: float, start_time: float,
             interrupt: DeferredInterrupt) -> RunSummary:
        system, error = self.system, None
        started = []
        try:
            for sub in system.subsystems:
                sub.setup(start_time, stop_time, system.start_values.get(sub.name, {}))
            # the subsystems in other processes initialise while the master's own do
            for sub in system.subsystems:
                if sub.asynchronous:
                    sub.start_initialize()
            for sub in system.subsystems:
                if not sub.asynchronous:
                    sub.start_initialize()
            for sub in system.subsystems:
                sub.finish_initialize()
            check_finite_outputs(system, start_time)
            self.scheme.initialize(system)
            advance = (self.scheme.step if self.discard is None
                       else self.discard.bind(system, self.scheme).step)
            for obs in self.observers:
                obs.started(system, start_time, step_size, n_steps)
                started.append(obs)
            self._notify(0, start_time, None)
            for k in range(n_steps):
                interrupt.check()
                t = start_time + k * step_size
                diagnostics = advance(k + 1, t, step_size)
                self._notify(k + 1, start_time + (k + 1) * step_size, diagnostics)
        except BaseException as exc:
            error = exc
            raise
        finally:
            for sub in system.subsystems:
                try:
                    sub.terminate()
                except Exception:  # keep the first error; free the other subsystems
                    log.warning("%s: terminate failed", sub.name, exc_info=True)
            for obs in started:
                obs.finished(error)
        return RunSummary(start_time, step_size, n_steps)

    def _notify(self, step: int, time: float, diagnostics) -> None:
        for obs in self.observers:
            obs.recorded(step, time, self.system, diagnostics)
