"""Retries of rejected steps in a study run (both solvers), and their record.

A vehicle FMU whose physics step fails (its Newton iteration does not converge) rejects the
step: the slave's ``do_step`` returns false, which pythonfmu reports as fmi2Discard. With
``solver.retry_min_step_s`` (default ``step_s / 8``) the study's execution retries such a
step in halves (:class:`cosim.master.retry.DiscardRetry`, down to that size) and the run
file lists every rejected attempt in ``/events/retries`` (``docs/results.md``).

The monolithic solver's step is pure (a new state from the old one), so a failed vehicle
step there is retried the same way by :func:`step_in_halves`, and recorded in the same table.

The master reports a retried macro step to the observers in its
:class:`~cosim.master.schemes.StepDiagnostics` (``retries``: start time, step size and
instance of each rejected attempt). The error messages of the rejections are not part of
them: :class:`DiscardNotingFmu` keeps the error of every step it rejects in a shared
:class:`RejectionNotes`, and :class:`RetryRecorder` pairs them with the attempts the
master retried, in order, per instance.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from cosim.errors import SubsystemError
from cosim.master.observers import Observer
from cosim.master.rejection import StepRejectedError
from cosim.master.retry import DiscardNotRetriedError
from cosim.results.events import RETRIES, RETRIES_TABLE, RetryEvent
from cosim.study.fmus import ParameterisedFmu

if TYPE_CHECKING:
    from cosim.results import RunWriter

log = logging.getLogger(__name__)

State = TypeVar("State")


def retry_table(writer: RunWriter) -> Callable[[RetryEvent], None]:
    """Declare ``/events/retries`` in ``writer`` (before its first sample); return the
    function that appends one event to it and logs it (one INFO line per retry)."""
    writer.define_events(RETRIES_TABLE)

    def record(event: RetryEvent) -> None:
        writer.append_event(RETRIES, event.row())
        log.info("%s", event.describe())

    return record


class RejectionNotes:
    """The errors of the steps the subsystems rejected, not yet paired with a retry."""

    def __init__(self) -> None:
        self._pending: list[StepRejectedError] = []

    def note(self, error: StepRejectedError) -> None:
        """Keep the error of one rejected step (in the order the steps were rejected)."""
        self._pending.append(error)

    def take(self, instance: str) -> str:
        """The message of the earliest pending rejection by ``instance`` (removed), or ``""``
        when there is none."""
        for k, error in enumerate(self._pending):
            if error.instance == instance:
                del self._pending[k]
                return str(error)
        return ""

    def clear(self) -> None:
        """Forget every pending rejection (after a macro step is recorded)."""
        self._pending.clear()


class DiscardNotingFmu(ParameterisedFmu):
    """A :class:`~cosim.study.fmus.ParameterisedFmu` that notes the error of every step it
    rejects (fmi2Discard) in ``notes`` before raising it on to the master (from the status
    check of :class:`~cosim.master.fmu.FmuSubsystem`, which both ``do_step`` and the
    ``advance`` fast path call on a status other than fmi2OK).

    Parameters
    ----------
    path, name, strings
        As :class:`~cosim.study.fmus.ParameterisedFmu`.
    notes
        Where the rejections go.
    """

    def __init__(self, path: str | Path, name: str, strings: Mapping[str, str],
                 notes: RejectionNotes) -> None:
        super().__init__(path, name, strings)
        self.notes = notes

    def failed_remotely(self, error: BaseException) -> None:
        """Note a rejection by this FMU's copy in a worker process
        (:class:`~cosim.master.remote.RemoteFmu`), which noted it in its own copy of the
        notes."""
        if isinstance(error, StepRejectedError):
            self.notes.note(error)

    def _check(self, call: str, status: int) -> None:
        # every FMI status other than fmi2OK passes here, on the fast path as well
        try:
            super()._check(call, status)
        except StepRejectedError as exc:
            self.notes.note(exc)
            raise


class RetryRecorder(Observer):
    """Records every retried attempt of the co-simulation's macro steps.

    After each macro step it turns the step's rejected attempts (``diagnostics.retries``)
    into :class:`~cosim.results.events.RetryEvent` s on both clocks, with the rejection's
    message from ``notes``, and hands each to ``record`` (:func:`retry_table`).
    An attempt the master did not retry (the run stopped) is not recorded: the run's error
    names it.

    Parameters
    ----------
    record
        Called with every event (the run file's ``/events/retries`` table).
    time_offset_s
        Run-clock time of the analysis origin t_in [s]: τ = t − t_in.
    notes
        The rejections noted by the FMUs (:class:`DiscardNotingFmu`).
    """

    def __init__(self, record: Callable[[RetryEvent], None], time_offset_s: float,
                 notes: RejectionNotes) -> None:
        self.record = record
        self.time_offset_s = float(time_offset_s)
        self.notes = notes
        self.events: list[RetryEvent] = []

    def recorded(self, step, time, system, diagnostics) -> None:
        if diagnostics is None:
            return
        for start, size, instance in diagnostics.retries:
            event = RetryEvent(step, start - self.time_offset_s, float(start), float(size),
                               instance, self.notes.take(instance))
            self.events.append(event)
            self.record(event)
        self.notes.clear()


def step_in_halves(step: Callable[[State, float], tuple[State, Any]], state: State, h: float,
                   min_step_s: float | None,
                   rejected: list[tuple[float, float, SubsystemError]]) -> tuple[State, Any]:
    """Take the pure step ``step(state, h)``; when a subsystem fails in it, take it as two
    halves (each of which may be halved again), down to ``min_step_s``.

    Parameters
    ----------
    step
        ``step(state, h) -> (new state, outputs)``, not changing ``state`` (the monolithic
        solver's step); ``state.t`` is the start time [s].
    state
        The state at the start of the step.
    h
        Step size [s].
    min_step_s
        Smallest piece [s]; ``None``: a failure is raised as it is.
    rejected
        Every failed attempt that was retried is appended as ``(start time [s], step size
        [s], error)``, in the order tried.

    Returns
    -------
    tuple
        What the last piece's ``step`` returned: the state at the end of the step and its
        outputs.

    Raises
    ------
    cosim.master.retry.DiscardNotRetriedError
        A failing piece whose half would be below ``min_step_s``, as the co-simulation's
        master reports it (its ``cause`` is the piece's failure).
    SubsystemError
        A failure with ``min_step_s`` ``None``.
    """
    try:
        return step(state, h)
    except DiscardNotRetriedError:
        raise
    except SubsystemError as exc:
        if min_step_s is None:
            raise
        half = 0.5 * h
        if half < min_step_s * (1.0 - 1e-12):
            raise DiscardNotRetriedError(
                exc, f"half the step, {half:.6g} s, is below the minimum step size "
                     f"{min_step_s:.6g} s") from exc
        rejected.append((float(state.t), h, exc))
    middle, _ = step_in_halves(step, state, half, min_step_s, rejected)
    return step_in_halves(step, middle, half, min_step_s, rejected)
