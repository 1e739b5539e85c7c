"""Event tables of a run file: ``/events/<name>``, one row per event, written as the run goes.

An event table is a one-dimensional HDF5 dataset of a compound (NumPy structured) dtype with
the attributes ``description``, ``fields`` and ``units`` (one unit per field). It is an
optional addition to layout version 1: a file without ``/events`` is a file of a run that
recorded none of these tables, and readers that do not know the group ignore it.

The tables written so far:

``contact_loss``
    every loss of wheel–rail contact found while the run went under the rigid-contact
    assumption (``solver.on_contact_loss``);
``retries``
    every macro-step attempt a subsystem rejected (fmi2Discard) and that was retried with
    smaller steps (``solver.retry_min_step_s``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.results.layout import vehicle_group, wheel_label

EVENTS_GROUP = "events"
"""Root group of the event tables."""

CONTACT_LOSS = "contact_loss"
"""Name of the contact-loss table, ``/events/contact_loss``."""

RETRIES = "retries"
"""Name of the retry table, ``/events/retries``."""

SUBSYSTEM_BYTES = 64
"""Length of the ``subsystem`` field of the retry table (UTF-8 bytes)."""

MESSAGE_BYTES = 512
"""Length of the ``message`` field of the retry table (UTF-8 bytes; longer ones are cut)."""


@dataclass(frozen=True)
class EventTableSpec:
    """Declaration of one event table.

    Attributes
    ----------
    name
        Table name, stored at ``/events/<name>``.
    fields
        ``(field name, NumPy dtype string, unit)`` of every column.
    description
        What one row is.
    """

    name: str
    fields: tuple[tuple[str, str, str], ...]
    description: str

    @property
    def dtype(self) -> np.dtype:
        """The structured dtype of one row."""
        return np.dtype([(name, kind) for name, kind, _ in self.fields])

    @property
    def units(self) -> list[str]:
        """Units of the fields, in order."""
        return [unit for _, _, unit in self.fields]


CONTACT_LOSS_TABLE = EventTableSpec(
    CONTACT_LOSS,
    (("vehicle", "i4", "1"), ("wheel", "i4", "1"), ("time_s", "f8", "s"),
     ("run_time_s", "f8", "s"), ("P_N", "f8", "N"), ("on_bridge", "?", "bool")),
    "loss of wheel-rail contact under the rigid-contact assumption: the first sample of a "
    "run of samples with the wheel's vertical load P <= 0; vehicle number (group "
    "vehicle_MM), wheel k = 1..8, analysis time tau and run-clock time t of that sample, "
    "its P, and whether the wheel was on the bridge",
)


@dataclass(frozen=True)
class ContactLossEvent:
    """One loss of wheel–rail contact under the rigid-contact assumption.

    Attributes
    ----------
    vehicle
        Vehicle number, 1-based from the front of the train (instance and group
        ``vehicle_MM``).
    wheel
        Wheel k = 1..8 (wheelset (k + 1) // 2, odd k left).
    time_s
        Analysis time τ [s] of the first sample with P ≤ 0.
    run_time_s
        The same instant on the run's clock t = τ + t_in [s].
    load_n
        The wheel's vertical load P = −Fz [N] at that sample (≤ 0).
    on_bridge
        The wheel's contact point was on the bridge.
    """

    vehicle: int
    wheel: int
    time_s: float
    run_time_s: float
    load_n: float
    on_bridge: bool

    @property
    def vehicle_name(self) -> str:
        """Instance and group name of the vehicle, ``vehicle_MM``."""
        return vehicle_group(self.vehicle)

    def describe(self) -> str:
        """``vehicle_01: wheel 6 (wheelset 3, right) lost contact at τ = ... s (...)``."""
        where = "on the bridge" if self.on_bridge else "off the bridge"
        return (f"{self.vehicle_name}: {wheel_label(self.wheel)} lost contact at "
                f"τ = {self.time_s:.6g} s (run clock t = {self.run_time_s:.6g} s, {where}): "
                f"vertical load P = {self.load_n / 1e3:.4g} kN <= 0")

    def row(self) -> tuple:
        """The event as a row of :data:`CONTACT_LOSS_TABLE`."""
        return (self.vehicle, self.wheel, self.time_s, self.run_time_s, self.load_n,
                self.on_bridge)

    @classmethod
    def from_row(cls, row: np.void) -> ContactLossEvent:
        """The event of one row of a ``contact_loss`` table."""
        return cls(int(row["vehicle"]), int(row["wheel"]), float(row["time_s"]),
                   float(row["run_time_s"]), float(row["P_N"]), bool(row["on_bridge"]))


RETRIES_TABLE = EventTableSpec(
    RETRIES,
    (("step", "i8", "1"), ("time_s", "f8", "s"), ("run_time_s", "f8", "s"),
     ("step_size_s", "f8", "s"), ("subsystem", f"S{SUBSYSTEM_BYTES}", "text"),
     ("message", f"S{MESSAGE_BYTES}", "text")),
    "a macro-step attempt rejected by a subsystem (fmi2Discard) and retried as two halves: "
    "macro step n (the step ending at sample n of /time), start of the attempt on the "
    "analysis clock tau and on the run clock t, the attempt's step size, the instance that "
    "rejected it and its error message (UTF-8)",
)


def _text_field(text: str, size: int) -> bytes:
    """``text`` as UTF-8, cut to ``size`` bytes without splitting a character."""
    data = text.encode("utf-8")
    return data if len(data) <= size else data[:size].decode("utf-8", "ignore").encode("utf-8")


@dataclass(frozen=True)
class RetryEvent:
    """One rejected macro-step attempt that was retried with two halves.

    Attributes
    ----------
    step
        Macro step n (1-based): the step from sample n − 1 to sample n of ``/time``.
    time_s
        Start of the rejected attempt on the analysis clock τ [s].
    run_time_s
        The same instant on the run's clock t = τ + t_in [s].
    step_size_s
        Step size of the rejected attempt [s] (the macro step, or a piece of it).
    subsystem
        Instance that rejected it (``vehicle_MM``, ``bridge``).
    message
        Its error message (FMI call, time and the FMU's own message), ``""`` if unknown.
    """

    step: int
    time_s: float
    run_time_s: float
    step_size_s: float
    subsystem: str
    message: str = ""

    def describe(self) -> str:
        """``vehicle_01 rejected the step from τ = ... s (run clock t = ... s) over ... s``."""
        why = f": {self.message}" if self.message else ""
        return (f"{self.subsystem} rejected the step from τ = {self.time_s:.6g} s (run clock "
                f"t = {self.run_time_s:.6g} s) over {self.step_size_s:.6g} s (macro step "
                f"{self.step}); retried as two steps of {self.step_size_s / 2:.6g} s{why}")

    def row(self) -> tuple:
        """The event as a row of :data:`RETRIES_TABLE`."""
        return (self.step, self.time_s, self.run_time_s, self.step_size_s,
                _text_field(self.subsystem, SUBSYSTEM_BYTES),
                _text_field(self.message, MESSAGE_BYTES))

    @classmethod
    def from_row(cls, row: np.void) -> RetryEvent:
        """The event of one row of a ``retries`` table."""
        return cls(int(row["step"]), float(row["time_s"]), float(row["run_time_s"]),
                   float(row["step_size_s"]), bytes(row["subsystem"]).decode("utf-8"),
                   bytes(row["message"]).decode("utf-8"))
