"""Stepping one subsystem inside a macro step: inputs, optional slopes, step, outputs, timing."""

from __future__ import annotations

from collections.abc import Iterable
from time import perf_counter

import numpy as np

from cosim.master.coupling import CoupledSystem
from cosim.master.variables import VariableType

REAL = VariableType.REAL


class SubsystemStepper:
    """Advances the subsystems of a :class:`CoupledSystem` and times them.

    With ``interpolate`` true, subsystems that can interpolate inputs get the start-of-step
    values (``start_inputs``, set by the scheme at the step start) with the slope towards the
    end-of-step values held in the input buffer; the buffer keeps the end-of-step values.
    """

    def __init__(self, system: CoupledSystem, interpolate: bool = False) -> None:
        self.system = system
        self.seconds = [0.0] * len(system.subsystems)
        self.interpolating = [interpolate and s.capabilities.can_interpolate_inputs
                              and len(system.inputs[REAL][b.inputs[REAL]]) > 0
                              for s, b in zip(system.subsystems, system.blocks, strict=True)]
        self.any_interpolating = any(self.interpolating)
        self.start_inputs = np.zeros(system.n_coupled)

    def advance(self, i: int, t: float, h: float) -> None:
        """Set inputs of subsystem ``i``, step it from ``t`` over ``h`` and read its outputs."""
        begin = perf_counter()
        if self.interpolating[i]:
            self._advance_interpolated(i, t, h)
        else:
            self.system.subsystems[i].advance(t, h)
        self.seconds[i] += perf_counter() - begin

    def start(self, i: int, t: float, h: float, restore: int | None) -> None:
        """Start the step of the asynchronous subsystem ``i`` (``start_advance``, after
        restoring its state ``restore`` when given); :meth:`finish` waits for it. Each is
        timed: for a subsystem in another process, the master's share of its step."""
        begin = perf_counter()
        self.system.subsystems[i].start_advance(t, h, restore)
        self.seconds[i] += perf_counter() - begin

    def finish(self, i: int) -> None:
        """Wait for the step :meth:`start` started and read its outputs."""
        begin = perf_counter()
        self.system.subsystems[i].finish_advance()
        self.seconds[i] += perf_counter() - begin

    def _advance_interpolated(self, i: int, t: float, h: float) -> None:
        sub = self.system.subsystems[i]
        sl = self.system.blocks[i].inputs[REAL]
        view = self.system.inputs[REAL][sl]
        end_values = view.copy()
        view[:] = self.start_inputs[sl]
        sub.set_inputs()
        view[:] = end_values
        sub.set_input_slopes((end_values - self.start_inputs[sl]) / h)
        sub.do_step(t, h)
        sub.get_outputs()

    def advance_all(self, order: Iterable[int], t: float, h: float) -> None:
        """Advance the subsystems with the indices in ``order`` without interpolation, timing
        each.

        Each subsystem's ``advance`` is looked up at the call, so a closure an FMU rebuilds
        (after ``expect_rollback``, say) is the one used.
        """
        seconds = self.seconds
        subsystems = self.system.subsystems
        before = perf_counter()
        for i in order:
            subsystems[i].advance(t, h)
            after = perf_counter()
            seconds[i] += after - before
            before = after

    def reset_timers(self) -> None:
        """Zero the per-subsystem wall times."""
        seconds = self.seconds
        for i in range(len(seconds)):
            seconds[i] = 0.0
