"""Loss of wheel–rail contact under the rigid-contact assumption, watched while a run goes.

With rigid normal contact (``train.contact = "rigid"``, the paper's assumption) a wheel
never leaves the rail: its normal force is a constraint force, and a vertical load
P = −Fz ≤ 0 means the constraint would have to pull the wheel onto the rail, so the
assumption has failed. After every accepted step (and at the start) both solvers hand the
wheel loads of every vehicle to a :class:`ContactLossMonitor`; a wheel whose P drops to
zero or below, having been positive at the previous sample, starts a new **event**. The
scenario's ``solver.on_contact_loss`` decides what follows:

``warn`` (default)
    one warning is logged per event and the event is stored in the run file's
    ``/events/contact_loss`` table (``docs/results.md``); the run goes on.
``stop``
    the event is stored and the run stops with a :class:`ContactLossError` naming the
    vehicle instance, the wheel, the time and P; the run file is closed ``failed`` and holds
    every sample up to and including the one where contact was lost.

With Hertz contact (``train.contact = "hertz"``) a wheel can leave the rail physically and
nothing is watched.

The co-simulation watches through :class:`ContactLossObserver`, which reads the vehicle
FMUs' interface outputs ``wheel[k].Fz`` (so it works for third-party vehicle FMUs as well);
the monolithic run passes the loads of its step outputs.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np

from cosim.errors import CosimError
from cosim.master.observers import Observer
from cosim.master.variables import VariableType
from cosim.results.events import ContactLossEvent
from cosim.results.layout import WHEELS_PER_VEHICLE

log = logging.getLogger(__name__)

POLICIES = ("stop", "warn")
"""Values of ``solver.on_contact_loss``."""

WARNED_EVENTS = 10
"""Losses of contact logged one warning each per run (policy ``warn``); later ones go to the
run file's event table only, with one warning saying so."""


class ContactLossError(CosimError, RuntimeError):
    """A wheel lost contact under the rigid-contact assumption with policy ``stop``.

    Attributes
    ----------
    events
        The events found at the sample that stopped the run (one or more wheels).
    """

    def __init__(self, events: Sequence[ContactLossEvent]) -> None:
        self.events = list(events)
        if not self.events:
            raise ValueError("a ContactLossError needs at least one event")
        super().__init__("; ".join(e.describe() for e in self.events)
                         + ", under the rigid-contact assumption "
                         "(solver.on_contact_loss = 'stop')")


class ContactLossMonitor:
    """Finds new losses of contact in the wheel loads of each sample and applies the policy.

    Parameters
    ----------
    policy
        ``"stop"`` or ``"warn"`` (see the module docstring).
    n_vehicles
        Vehicles of the train, numbered 1.. from the front.
    time_offset_s
        Run-clock time of the analysis origin t_in [s]: τ = t − t_in.
    record
        Called with every new event before the policy acts (the run file's event table).
    """

    def __init__(self, policy: str, n_vehicles: int, time_offset_s: float,
                 record: Callable[[ContactLossEvent], None] | None = None) -> None:
        if policy not in POLICIES:
            raise ValueError(f"contact-loss policy must be one of {POLICIES}, not {policy!r}")
        self.policy = policy
        self.time_offset_s = float(time_offset_s)
        self.record = record
        self.events: list[ContactLossEvent] = []
        self._lost = np.zeros((n_vehicles, WHEELS_PER_VEHICLE), dtype=bool)

    def check(self, run_time_s: float, loads: Sequence[np.ndarray],
              on_bridge: Sequence[np.ndarray]) -> list[ContactLossEvent]:
        """Check one sample.

        Parameters
        ----------
        run_time_s
            Time of the sample on the run's clock t [s].
        loads
            Vertical load P = −Fz [N] of the wheels of each vehicle, (8,) each.
        on_bridge
            Whether each wheel's contact point is on the bridge, (8,) each.

        Returns
        -------
        list of ContactLossEvent
            The new events of this sample (policy ``warn``).

        Raises
        ------
        ContactLossError
            Policy ``stop`` and at least one new event.
        """
        p = np.asarray(loads, dtype=float).reshape(self._lost.shape)
        lost = p <= 0.0
        newly = lost & ~self._lost
        self._lost = lost
        if not newly.any():  # the usual sample: nothing new, nothing more to form
            return []
        new = np.argwhere(newly)
        on = np.asarray(on_bridge, dtype=bool).reshape(self._lost.shape)
        tau = run_time_s - self.time_offset_s
        events = [ContactLossEvent(int(m) + 1, int(k) + 1, tau, float(run_time_s),
                                   float(p[m, k]), bool(on[m, k])) for m, k in new]
        self.events += events
        if self.record is not None:
            for event in events:
                self.record(event)
        if self.policy == "stop":
            raise ContactLossError(events)
        for number, event in enumerate(events, start=len(self.events) - len(events) + 1):
            if number <= WARNED_EVENTS:
                log.warning("%s under the rigid-contact assumption", event.describe())
            if number == WARNED_EVENTS:
                log.warning("further losses of contact are recorded in the run file "
                            "(/events/contact_loss) without a warning each")
        return events


class ContactLossObserver(Observer):
    """Hands the loads P = −``wheel[k].Fz`` of every vehicle FMU to a
    :class:`ContactLossMonitor` after every recorded instant (the start and each accepted
    macro step). Place it after the run file's recorder, so that the sample where contact
    is lost is in the file when policy ``stop`` ends the run.

    Parameters
    ----------
    monitor
        The monitor.
    vehicles
        Instance names of the vehicle FMUs, from the front of the train.
    """

    def __init__(self, monitor: ContactLossMonitor, vehicles: Sequence[str]) -> None:
        self.monitor = monitor
        self.vehicles = list(vehicles)

    def started(self, system, start_time, step_size, n_steps) -> None:
        real = {n: k for k, n in enumerate(system.output_names[VariableType.REAL])}
        boolean = {n: k for k, n in enumerate(system.output_names[VariableType.BOOLEAN])}
        self._real = system.outputs[VariableType.REAL]
        self._bool = system.outputs[VariableType.BOOLEAN]
        wheels = range(1, WHEELS_PER_VEHICLE + 1)
        self._fz = np.array([[real[f"{v}.wheel[{k}].Fz"] for k in wheels]
                             for v in self.vehicles], dtype=int)
        self._on = np.array([[boolean[f"{v}.wheel[{k}].on_bridge"] for k in wheels]
                             for v in self.vehicles], dtype=int)

    def recorded(self, step, time, system, diagnostics) -> None:
        self.monitor.check(time, -self._real[self._fz], self._bool[self._on])
