"""A vehicle step that fails in a study run is retried with smaller steps, and recorded.

The vehicle physics is patched (``VehicleModel.step``; the project's pythonfmu slaves run
in this process, see ``test_study_run_faults.py``) to fail, as a genuinely stiff event
would, on every step longer than ``MAX_STEP_S`` that ends in the run-clock window
``WINDOW_S``: the macro steps 0.30 → 0.31 s and 0.31 → 0.32 s (H = 10 ms). Under the
default ``solver.retry_min_step_s`` (H/8) each is taken as two halves, which fail again and
are taken as two quarters of 2.5 ms each: three rejected attempts per macro step. The
vehicle FMU reports the failure as fmi2Discard (its ``do_step`` returns false); the
monolithic solver's vehicle step raises.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from study_fault_scenario import (
    ENTRY_TIME_S,
    STEP_S,
    assert_first_samples_equal,
    cli_arguments,
    scenario,
)

from cosim.cli import main
from cosim.errors import ConfigurationError
from cosim.master.fmu import StepDiscardedError
from cosim.master.retry import DiscardNotRetriedError
from cosim.results import RunFile
from cosim.study.run import run_scenario
from vehicle_fmu.model import VehicleModel, VehicleStepError

WINDOW_S = (0.301, 0.321)
"""Run-clock window (open, closed] of step end times in which long vehicle steps fail [s];
its ends lie between grid instants of every step size tried."""
MAX_STEP_S = 0.003
"""Vehicle steps longer than this fail in the window [s] (quarters of H = 2.5 ms pass)."""
FIRST_RETRIED_STEP = 31
"""Macro step 0.30 → 0.31 s: the first whose end lies in the window."""
SOLVERS = ("cosim", "monolithic")


def _failing_vehicle_step(original):
    def step(self, state, h, *args, **kwargs):
        t_end = state.t + h
        if WINDOW_S[0] < t_end <= WINDOW_S[1] and h > MAX_STEP_S:
            raise VehicleStepError(t_end, "increment", 12.5)
        return original(self, state, h, *args, **kwargs)

    return step


def expected_attempts(n_steps: int, min_step_s: float) -> list[tuple[int, float, float]]:
    """(macro step, run-clock start [s], size [s]) of every attempt the injected failure
    rejects under halving down to ``min_step_s``, in the order tried (written out from the
    injection, independently of the solvers)."""
    out = []

    def attempt(n: int, t: float, h: float) -> None:
        if WINDOW_S[0] < t + h <= WINDOW_S[1] and h > MAX_STEP_S and h / 2 >= min_step_s:
            out.append((n, t, h))
            attempt(n, t, h / 2)
            attempt(n, t + h / 2, h / 2)

    for k in range(n_steps):
        attempt(k + 1, k * STEP_S, STEP_S)
    return out


class _Capture(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run files: the clean co-simulation, and per solver the retried run with the INFO
    lines its retries logged."""
    folder = tmp_path_factory.mktemp("retry")
    out = {"clean": folder / "clean.h5"}
    run_scenario(scenario(), out["clean"])
    handler = _Capture()
    logger = logging.getLogger("cosim.study.retries")
    logger.addHandler(handler)
    level = logger.level
    logger.setLevel(logging.INFO)
    try:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(VehicleModel, "step", _failing_vehicle_step(VehicleModel.step))
            for solver in SOLVERS:
                handler.messages.clear()
                path = folder / f"{solver}.h5"
                run_scenario(scenario(), path, solver=solver)
                out[solver] = (path, list(handler.messages))
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    return out


@pytest.mark.parametrize("solver", SOLVERS)
def test_retries_table_lists_exactly_the_rejected_attempts(runs, solver):
    """Six rejected attempts, (step 31, 0.30 s, 10 ms), (31, 0.30 s, 5 ms), (31, 0.305 s,
    5 ms) and the same for step 32 from 0.31 s, each with the instance vehicle_01, τ = t − t_in
    and the physics' message naming the failed step's end; one INFO line each. Times to
    1e-12 s (sums of binary fractions of the step on the integer grid)."""
    path, logged = runs[solver]
    with RunFile(path) as run:
        events = run.retry_events()
        n_steps = run.samples - 1
    expected = expected_attempts(n_steps, STEP_S / 8)
    assert len(expected) == 6
    assert [(e.step, e.subsystem) for e in events] == [(n, "vehicle_01") for n, _, _ in expected]
    for event, (_, t, h) in zip(events, expected, strict=True):
        assert event.run_time_s == pytest.approx(t, abs=1e-12)
        assert event.time_s == pytest.approx(t - ENTRY_TIME_S, abs=1e-12)
        assert event.step_size_s == pytest.approx(h, rel=1e-12)
        assert f"vehicle step to t = {t + h:.6g} s did not converge" in event.message
    assert len(logged) == len(events)
    for line, event in zip(logged, events, strict=True):
        assert line.startswith(f"vehicle_01 rejected the step from τ = {event.time_s:.6g} s "
                               f"(run clock t = {event.run_time_s:.6g} s) over "
                               f"{event.step_size_s:.6g} s (macro step {event.step})")


def test_retried_run_completes_and_keeps_the_clean_samples_before_the_retry(runs):
    """The retried co-simulation completes on the macro grid of the clean run (same sample
    count and times: only the macro instants are recorded) and its samples up to the start
    of the first retried step (t = 0.30 s) are the clean run's, bit for bit."""
    path, _ = runs["cosim"]
    with RunFile(path) as run, RunFile(runs["clean"]) as clean:
        assert run.status == "completed"
        assert run.samples == clean.samples
        np.testing.assert_array_equal(run.time, clean.time)
    assert_first_samples_equal(path, runs["clean"], FIRST_RETRIED_STEP)


def test_retried_cosimulation_is_the_monolithic_solution_on_the_retried_grid(runs):
    """A converged implicit co-simulation reproduces the monolithic discrete solution
    (``docs/interface.md`` §5); retried in the same pieces, both solvers took the same
    non-uniform grid (quarter steps over 0.30–0.32 s), so they agree to 1e-5 of each
    signal's peak as on the uniform grid (``tests/integration/test_study_run.py``; measured
    2e-8). The retried grid shows: the clean run differs from them by more than 1e-4 of the
    peak wheel load after the window."""
    cosim, mono = runs["cosim"][0], runs["monolithic"][0]
    with RunFile(cosim) as a, RunFile(mono) as b, RunFile(runs["clean"]) as clean:
        np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-12)
        for key in ("bridge/midpoint_uz", "bridge/midpoint_ur", "vehicle_01/P",
                    "vehicle_01/Q"):
            x, y = a.signal(key), b.signal(key)
            assert np.abs(x - y).max() <= 1e-5 * np.abs(x).max(), key
        p, p_clean = a.signal("vehicle_01/P"), clean.signal("vehicle_01/P")
        assert np.abs(p - p_clean).max() > 1e-4 * np.abs(p).max()


@pytest.mark.parametrize("solver", SOLVERS)
def test_retry_below_the_minimum_step_stops_the_run_naming_it(tmp_path, capsys, monkeypatch,
                                                              runs, solver):
    """With ``retry_min_step_s = 5 ms`` the halves of step 31 fail and their halves would
    be 2.5 ms: ``cosim run`` exits with status 2 and one error naming the vehicle instance,
    the failing attempt's time, the step size not tried and the minimum; the file is
    ``failed`` and holds the clean samples up to t = 0.30 s, bit for bit; the abandoned
    step's attempts are not in the retries table."""
    monkeypatch.setattr(VehicleModel, "step", _failing_vehicle_step(VehicleModel.step))
    path = tmp_path / "stopped.h5"
    capsys.readouterr()
    assert main(cli_arguments(path, solver__kind=solver, solver__retry_min_step_s=0.005)) == 2
    err = [line for line in capsys.readouterr().err.splitlines()
           if line.startswith("cosim run: error: ")]
    fails = ("fmi2DoStep failed at t = 0.3 s: returned fmi2Discard (t = 0.3 s: "
             if solver == "cosim" else "step failed at t = 0.305 s: VehicleStepError: ")
    assert err == [f"cosim run: error: vehicle_01: {fails}vehicle step to t = 0.305 s did not "
                   "converge: increment 1.250e+01" + (")" if solver == "cosim" else "")
                   + "; not retried: half the step, 0.0025 s, is below the minimum step "
                   "size 0.005 s"]
    with RunFile(path) as run:
        assert run.status == "failed"
        assert run.samples == FIRST_RETRIED_STEP
        assert run.retry_events() == []
    reference = runs["clean"] if solver == "cosim" else runs["monolithic"][0]
    assert_first_samples_equal(path, reference, FIRST_RETRIED_STEP)


def test_retries_off_stop_the_run_with_the_discard(tmp_path, monkeypatch):
    """``retry_min_step_s = 0`` switches retries off: the first rejected step stops the run
    with the FMU's ``StepDiscardedError`` (not a refused retry), the file has no retries
    table."""
    monkeypatch.setattr(VehicleModel, "step", _failing_vehicle_step(VehicleModel.step))
    path = tmp_path / "off.h5"
    with pytest.raises(StepDiscardedError) as info:
        run_scenario(scenario(solver__retry_min_step_s=0), path)
    assert not isinstance(info.value, DiscardNotRetriedError)
    assert str(info.value).startswith("vehicle_01: fmi2DoStep failed at t = 0.3 s")
    with RunFile(path) as run:
        assert run.status == "failed"
        assert run.samples == FIRST_RETRIED_STEP
        assert run.retry_events() is None


def test_a_monolithic_convergence_failure_after_a_retry_names_its_macro_step(tmp_path,
                                                                             monkeypatch):
    """Steps 31 and 32 are retried in quarters; the contact solve of step 40 (0.39 → 0.40 s)
    is then allowed one Newton iteration, which cannot converge with the wheels on the
    bridge. The error names step 40, as the run counts it, not the 8th step since the
    system's last change of step size; the file keeps the 39 steps before it."""
    from cosim.errors import ConvergenceError
    from cosim.monolithic.system import _ContactSolve

    monkeypatch.setattr(VehicleModel, "step", _failing_vehicle_step(VehicleModel.step))
    solve = _ContactSolve.run

    def one_iteration_at_step_40(self, guess):
        if abs(self.t_end - 40 * STEP_S) < 1e-9:
            self.system.max_iterations = 1
        return solve(self, guess)

    monkeypatch.setattr(_ContactSolve, "run", one_iteration_at_step_40)
    path = tmp_path / "unconverged.h5"
    with pytest.raises(ConvergenceError, match=r"contact solve did not converge at step 40 "
                       r"\(t = 0\.4 s\) after 1 iterations") as info:
        run_scenario(scenario(), path, solver="monolithic")
    assert info.value.step == 40 and info.value.__cause__.step == 8
    with RunFile(path) as run:
        assert run.status == "failed"
        assert run.samples == 40  # τ = 0 and steps 1 .. 39


def test_retry_min_step_is_validated_with_its_key():
    """Default H/8 (three halvings), 0 means off; a negative value and one not below
    ``solver.step_s`` are refused, each naming its key."""
    assert scenario().solver.retry_min_step == pytest.approx(STEP_S / 8, rel=1e-15)
    assert scenario(solver__retry_min_step_s=0).solver.retry_min_step is None
    for value, text in ((-0.001, "solver.retry_min_step_s: must not be negative, got -0.001"),
                        (STEP_S, "solver.retry_min_step_s: must be smaller than "
                                 "solver.step_s (0.01 s) or 0 (no retry), got 0.01")):
        with pytest.raises(ConfigurationError) as info:
            scenario(solver__retry_min_step_s=value)
        assert text in str(info.value)


def test_explicit_scheme_retries_from_the_saved_states(tmp_path, monkeypatch):
    """Under explicit Gauss–Seidel the retry returns every FMU to the step start from the
    states it saves at each macro step (the project's FMUs can get and set their states):
    the run completes with the same six rejected attempts, and saving the states changes
    nothing before the retry (the samples up to t = 0.30 s equal a clean explicit run's bit
    for bit)."""
    explicit = {"solver__implicit": False}
    clean = tmp_path / "clean.h5"
    run_scenario(scenario(**explicit), clean)
    monkeypatch.setattr(VehicleModel, "step", _failing_vehicle_step(VehicleModel.step))
    path = tmp_path / "explicit.h5"
    run_scenario(scenario(**explicit), path)
    with RunFile(path) as run:
        assert run.status == "completed"
        attempts = [(e.step, e.run_time_s, e.step_size_s) for e in run.retry_events()]
        n_steps = run.samples - 1
    np.testing.assert_allclose(attempts, expected_attempts(n_steps, STEP_S / 8), atol=1e-12)
    assert_first_samples_equal(path, clean, FIRST_RETRIED_STEP)
