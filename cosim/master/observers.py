"""Observers of an execution: in-memory recorder, per-step diagnostics, progress bar.

An observer is told ``started(system, start_time, step_size, n_steps)`` once the subsystems
are initialized, ``recorded(step, time, system, diagnostics)`` at the start time (step 0,
``diagnostics`` None) and after every macro step, and ``finished(error)`` at the end (``error``
is the exception that stopped the run, or None). Recorders read the system's output buffers
(every output of every subsystem, named ``instance.variable``) and must copy what they keep.
"""

from __future__ import annotations

import numpy as np

from cosim.master.coupling import CoupledSystem
from cosim.master.schemes import StepDiagnostics
from cosim.master.variables import TYPES


class Observer:
    """Base class with no-op hooks."""

    def started(self, system: CoupledSystem, start_time: float, step_size: float,
                n_steps: int) -> None:
        """The subsystems are initialized; outputs at ``start_time`` are in the buffers."""

    def recorded(self, step: int, time: float, system: CoupledSystem,
                 diagnostics: StepDiagnostics | None) -> None:
        """Outputs at ``time`` (after macro step ``step``) are in the buffers."""

    def finished(self, error: BaseException | None) -> None:
        """The run ended, normally (``error`` None) or with ``error``."""


def output_columns(system: CoupledSystem) -> list[str]:
    """Names ``instance.variable`` of all recorded outputs: Real, then Integer, then Boolean."""
    return [n for t in TYPES for n in system.output_names[t]]


def output_units(system: CoupledSystem) -> list[str]:
    """Declared units of :func:`output_columns` (``""`` where none)."""
    units = []
    for t in TYPES:
        for ref in system.output_names[t]:
            instance, variable = ref.split(".", 1)
            units.append(system.subsystems[system.index[instance]].variables[variable].unit)
    return units


class MemoryRecorder(Observer):
    """Keeps every recorded time and output in memory (preallocated for the whole run).

    After the run, ``time`` (shape (n,)) and ``values(name)`` (shape (n,)) give the results;
    after a failed run they hold the steps completed.
    """

    def started(self, system, start_time, step_size, n_steps) -> None:
        self.columns = output_columns(system)
        self._times = np.full(n_steps + 1, np.nan)
        self._rows = {t: np.zeros((n_steps + 1, len(system.outputs[t])), dtype=t.dtype)
                      for t in TYPES}
        self._kept = [(self._rows[t], system.outputs[t]) for t in TYPES
                      if len(system.outputs[t])]
        self._count = 0

    def recorded(self, step, time, system, diagnostics) -> None:
        self._times[step] = time
        for rows, values in self._kept:
            rows[step] = values
        self._count = step + 1

    @property
    def time(self) -> np.ndarray:
        """Recorded times [s]."""
        return self._times[: self._count].copy()

    def table(self) -> np.ndarray:
        """All recorded outputs as floats, shape (n_times, n_columns)."""
        return np.hstack([self._rows[t][: self._count].astype(float) for t in TYPES])

    def values(self, name: str) -> np.ndarray:
        """The history of output ``instance.variable``."""
        return self.table()[:, self.columns.index(name)]


class DiagnosticsRecorder(Observer):
    """Keeps the :class:`StepDiagnostics` of every macro step (``steps``)."""

    def started(self, system, start_time, step_size, n_steps) -> None:
        self.steps: list[StepDiagnostics] = []
        self.subsystems = [s.name for s in system.subsystems]

    def recorded(self, step, time, system, diagnostics) -> None:
        if diagnostics is not None:
            self.steps.append(diagnostics)

    @property
    def iterations(self) -> np.ndarray:
        """Iterations per macro step."""
        return np.array([d.iterations for d in self.steps])

    @property
    def seconds(self) -> np.ndarray:
        """Wall time per subsystem and step [s], shape (n_steps, n_subsystems)."""
        return np.array([d.seconds for d in self.steps])

    @property
    def outcomes(self) -> list[str]:
        """Outcome per macro step (``explicit``, ``converged``, ``warned``, ``accepted``)."""
        return [d.outcome for d in self.steps]

    @property
    def retries(self) -> list[tuple[int, float, float, str]]:
        """Every rejected attempt: ``(macro step, start time [s], step size [s], instance)``."""
        return [(d.step, t, h, name) for d in self.steps for t, h, name in d.retries]


class ProgressBar(Observer):
    """A tqdm progress bar over the macro steps (on standard error)."""

    def __init__(self, **tqdm_options) -> None:
        self.options = tqdm_options

    def started(self, system, start_time, step_size, n_steps) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=n_steps, unit="step", **self.options)

    def recorded(self, step, time, system, diagnostics) -> None:
        if step:
            self.bar.update(1)
            if diagnostics is not None and diagnostics.iterations > 1:
                self.bar.set_postfix(t=f"{time:.4g}", it=diagnostics.iterations, refresh=False)

    def finished(self, error) -> None:
        self.bar.close()
