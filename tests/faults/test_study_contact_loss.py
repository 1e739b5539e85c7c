"""Loss of wheel–rail contact under the rigid-contact assumption in a study run: the policy
``solver.on_contact_loss`` (``warn``: log and record the events; ``stop``: a
``ContactLossError`` and a failed run file holding every sample up to the loss), in both
solvers, on a real scenario whose wheels lose contact (``study_fault_scenario``)."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from study_fault_scenario import ENTRY_TIME_S, assert_prefix_of, cli_arguments, scenario

from cosim.cli import main
from cosim.results import RunFile
from cosim.study.contact_loss import ContactLossError
from cosim.study.run import run_scenario

SOLVERS = ("cosim", "monolithic")


def _run(path, solver, **overrides):
    try:
        run_scenario(scenario(**overrides), path, solver=solver)
    except ContactLossError as exc:
        return exc
    return None


@pytest.fixture(scope="module")
def warned(tmp_path_factory):
    """Per solver: (run file, warnings logged) of the run with the default policy ``warn``."""
    out = {}
    folder = tmp_path_factory.mktemp("warned")
    handler = _Capture()
    logger = logging.getLogger("cosim.study.contact_loss")
    logger.addHandler(handler)
    try:
        for solver in SOLVERS:
            handler.records.clear()
            assert _run(folder / f"{solver}.h5", solver) is None
            out[solver] = (folder / f"{solver}.h5", list(handler.records))
    finally:
        logger.removeHandler(handler)
    return out


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """Per solver: (run file, error) of the run with policy ``stop``."""
    folder = tmp_path_factory.mktemp("stopped")
    return {solver: (folder / f"{solver}.h5",
                     _run(folder / f"{solver}.h5", solver, solver__on_contact_loss="stop"))
            for solver in SOLVERS}


class _Capture(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def _onsets(load: np.ndarray) -> list[tuple[int, int]]:
    """(sample, wheel 1..8) of every start of a run of samples with P <= 0."""
    lost = load <= 0.0
    start = lost & ~np.vstack([np.zeros((1, lost.shape[1]), bool), lost[:-1]])
    return [(int(i), int(k) + 1) for i, k in np.argwhere(start)]


@pytest.mark.parametrize("solver", SOLVERS)
def test_warn_records_every_loss_that_the_wheel_loads_show(warned, solver):
    """The scenario really loses contact: the recorded P of some wheels drops to zero or
    below while rigid contact holds the wheel on the rail. Each start of a run of samples
    with P <= 0, found here from the P signal, is exactly one event of
    ``/events/contact_loss`` (vehicle, wheel, τ of that sample, run clock τ + t_in, its P
    and whether it is on the bridge), the same as the results layer's rigid-contact check
    finds in the stored signals after the run, and one logged warning naming vehicle_01, the
    wheel, both times and P in kN; the run goes on to the end (status completed)."""
    path, records = warned[solver]
    with RunFile(path) as run:
        assert run.status == "completed"
        load, time = run.signal("vehicle_01/P"), run.time
        on = run.signal("vehicle_01/on_bridge")
        events = run.contact_loss_events()
        after_the_run = run.metrics()["contact"]
        assert run.time[-1] == pytest.approx(1.2, abs=0.01)
    onsets = _onsets(load)
    assert onsets, "the scenario no longer loses contact"
    assert [(np.searchsorted(time, e.time_s), e.wheel) for e in events] == onsets
    for event, (i, k) in zip(events, onsets, strict=True):
        assert event.vehicle == 1 and event.time_s == time[i]
        assert event.run_time_s == pytest.approx(time[i] + ENTRY_TIME_S, abs=1e-12)
        assert event.load_n == load[i, k - 1] <= 0.0 and event.on_bridge == on[i, k - 1]
    # the results layer's rigid-contact check, run on the stored signals after the run
    assert after_the_run["events"] == len(events)
    listed = [(e["vehicle"], e["wheel"], e["start_s"]) for e in after_the_run["first_events"]]
    assert listed == [(e.vehicle_name, e.wheel, e.time_s) for e in events][:len(listed)]
    assert len(records) == len(events)
    for record, event in zip(records, events, strict=True):
        text = record.getMessage()
        assert text.startswith(f"vehicle_01: wheel {event.wheel} (wheelset")
        assert f"τ = {event.time_s:.6g} s" in text
        assert f"run clock t = {event.run_time_s:.6g} s" in text
        assert f"P = {event.load_n / 1e3:.4g} kN" in text


@pytest.mark.parametrize("solver", SOLVERS)
def test_stop_ends_the_run_at_the_first_loss_and_keeps_every_sample(warned, stopped, solver):
    """Policy ``stop`` raises a ContactLossError naming vehicle_01, each wheel that lost
    contact at the first such sample, the time and P; the run file is failed with that
    message, holds the events of that sample, and its samples are the warned run's up to and
    including that sample, bit for bit (the same code in one process)."""
    warned_path, _ = warned[solver]
    path, error = stopped[solver]
    with RunFile(warned_path) as run:
        events = run.contact_loss_events()
        first = [e for e in events if e.time_s == events[0].time_s]
        index = int(np.searchsorted(run.time, first[0].time_s))
    assert isinstance(error, ContactLossError)
    assert error.events == first
    message = str(error)
    for event in first:
        assert f"vehicle_01: wheel {event.wheel} " in message
        assert f"P = {event.load_n / 1e3:.4g} kN" in message
    assert f"τ = {first[0].time_s:.6g} s" in message and "on_contact_loss = 'stop'" in message
    assert assert_prefix_of(path, warned_path) == index + 1
    with RunFile(path) as run:
        assert run.status == "failed"
        assert run.attr("error") == f"ContactLossError: {message}"
        assert run.contact_loss_events() == first


def test_hertz_contact_may_lose_contact_without_the_policy(tmp_path):
    """With Hertz contact a wheel leaving the rail is physical: the same scenario with policy
    ``stop`` runs to the end although some wheel loads reach P = 0 (the Hertz force of an
    open gap), and the file has no contact-loss table (nothing was watched)."""
    path = tmp_path / "hertz.h5"
    assert _run(path, "cosim", train__contact="hertz", solver__on_contact_loss="stop") is None
    with RunFile(path) as run:
        assert run.status == "completed"
        assert (run.signal("vehicle_01/P") <= 0.0).any()
        assert run.contact_loss_events() is None and "contact_loss" not in run.event_tables()


def test_cosim_run_stops_with_the_error_on_standard_error(tmp_path, capsys, stopped):
    """``cosim run`` with policy ``stop``: exit status 2, the error as one paragraph on
    standard error (``cosim run: error: vehicle_01: wheel ...``), nothing on standard output,
    and the partial run file kept, equal to the one the Python API wrote."""
    path = tmp_path / "cli.h5"
    capsys.readouterr()
    assert main(cli_arguments(path, solver__on_contact_loss="stop")) == 2
    captured = capsys.readouterr()
    expected = str(stopped["cosim"][1])
    assert captured.err.endswith(f"cosim run: error: {expected}\n") and captured.out == ""
    with RunFile(stopped["cosim"][0]) as api:
        assert assert_prefix_of(path, api.path) == api.samples
