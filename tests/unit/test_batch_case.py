"""One case run in-process: files, metrics against closed forms, failures, runner lookup."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.batch.case import run_case
from cosim.batch.record import COMPLETED, FAILED, CaseRecord
from cosim.batch.references import MissingFunctionError, resolve
from cosim.batch.store import SweepStore
from cosim.batch.sweep import DEFAULT_RUNNER, Case
from cosim.batch.testing import oscillator_response, read_metrics_file
from cosim.paths import REPO_ROOT
from cosim.scenario.config import load_scenario

PAPER = load_scenario(REPO_ROOT / "examples" / "paper.toml")
RUNNER = "cosim.batch.testing:passage_runner"
METRICS = "cosim.batch.testing:read_metrics_file"


def _case(**parameters) -> Case:
    return Case("case-" + "-".join(f"{v}" for v in parameters.values()), parameters,
                dict(parameters))


@pytest.mark.parametrize(("start_s", "front_m", "span"), [(0.54, 18.0, 1), (3.11, 103.67, 3),
                                                          (5.67, 189.0, 5)])
def test_paper_timings_put_the_front_on_the_named_span(tmp_path, start_s, front_m, span):
    """Paper: 0.54 / 3.11 / 5.67 s put the first vehicle at the midpoints of spans 1, 3, 5
    (18, 103.5, 189 m of 36 + 45 + 45 + 45 + 36 m) at 33.33 m/s; v·t to 0.01 m (rounding of
    the published times to 0.01 s is 0.33 m, so the span is what is compared)."""
    record = run_case(_case(**{"earthquake.start_s": start_s}), PAPER, str(tmp_path), RUNNER,
                      METRICS)
    assert record.status == COMPLETED, record.traceback
    assert record.metrics["front_at_earthquake_m"] == pytest.approx(front_m, abs=0.01)
    assert record.metrics["span_at_earthquake"] == span
    # paper: the first vehicle is on the deck for 6.82 s at 120 km/h
    assert record.metrics["first_vehicle_on_bridge_s"] == pytest.approx(6.82, abs=0.005)


def test_a_completed_case_leaves_scenario_result_and_record(tmp_path):
    case = _case(**{"train.speed_kmh": 160})
    record = run_case(case, PAPER, str(tmp_path), RUNNER, METRICS)
    store = SweepStore(tmp_path)
    scenario = load_scenario(store.scenario_path(case.case_id))
    assert scenario.train.speed_kmh == 160.0
    assert scenario.output.directory == str(store.cases)
    assert read_metrics_file(store.result_path(case.case_id)) == record.metrics
    assert not list(store.cases.glob("*.partial.h5"))
    assert CaseRecord.from_json(store.record_path(case.case_id).read_text()) == record
    assert record.wall_time_s > 0


def test_a_broken_parameter_fails_with_its_error_and_traceback(tmp_path):
    record = run_case(_case(**{"train.speed_kmh": -5.0}), PAPER, str(tmp_path), RUNNER,
                      METRICS)
    assert record.status == FAILED
    assert record.error.startswith("ConfigurationError") and "train.speed_kmh" in record.error
    assert "Traceback (most recent call last)" in record.traceback
    assert record.metrics == {} and record.result == ""


def test_a_runner_exception_fails_the_case_and_keeps_no_result(tmp_path):
    case = _case(**{"earthquake.start_s": 60.0})
    record = run_case(case, PAPER, str(tmp_path), RUNNER, METRICS)
    assert record.status == FAILED and "after the train left" in record.error
    assert "passage_metrics" in record.traceback
    assert not SweepStore(tmp_path).result_path(case.case_id).exists()


def test_missing_runner_is_named_in_the_error():
    with pytest.raises(MissingFunctionError, match="no_such_module"):
        resolve("no_such_module.run:go", "case runner")
    with pytest.raises(MissingFunctionError, match="has no 'nothing'"):
        resolve("cosim.batch.testing:nothing")
    with pytest.raises(MissingFunctionError, match="module:function"):
        resolve("cosim.batch.testing")
    assert resolve(RUNNER).__name__ == "passage_runner"


def test_default_runner_is_resolved_only_when_asked(tmp_path):
    """Importing cosim.batch (its package, sweep, case and references) does not import the
    study package: checked in a fresh interpreter, since this one may have imported it for
    other tests. Asked for, the default runner is the study's run_scenario_file; a runner
    whose module is missing fails the case and is named in its error."""
    code = ("import sys, cosim.batch, cosim.batch.sweep, cosim.batch.case, "
            "cosim.batch.references; "
            "print(sorted(m for m in sys.modules if m.startswith('cosim.study')))")
    fresh = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, timeout=120)
    assert fresh.stdout.strip() == "[]", fresh.stdout
    from cosim.study.run import run_scenario_file

    assert resolve(DEFAULT_RUNNER) is run_scenario_file
    record = run_case(_case(**{"train.speed_kmh": 120}), PAPER, str(tmp_path),
                      "cosim.no_such_study.run:run_scenario_file", METRICS)
    assert record.status == FAILED and "MissingFunctionError" in record.error


def test_oscillator_runner_matches_an_independent_ode_solution():
    """The benchmark runner's Newmark (average acceleration) response of a 3-storey chain
    against scipy's RK45 at rtol 1e-9. Newmark's phase drift in the dominant 1.5 Hz mode is
    ω·t·(ωh)²/12 = 9.4·6.8·7.4e-6 ≈ 5e-4 rad over the 6.8 s window at h = 1 ms; the higher
    modes carry little of the top displacement, so 0.1 % of the peak bounds the gap."""
    from scipy.integrate import solve_ivp

    scenario = PAPER.with_overrides({"solver.step_s": 0.001, "train.vehicles": 1,
                                     "earthquake.start_s": 0.5})
    history, metrics = oscillator_response(scenario, dofs=3, iterations=1)
    h = scenario.solver.step_s
    n = 3
    omega1 = 2 * np.pi * 1.5
    k = (omega1 / (2 * np.sin(np.pi / (2 * (2 * n + 1))))) ** 2
    stiffness = k * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
    stiffness[-1, -1] = k
    damping = 0.02 * omega1 * np.eye(n) + 0.02 / omega1 * stiffness
    assert np.linalg.eigvalsh(stiffness)[0] == pytest.approx(omega1**2, rel=1e-12)

    def ground(t: float) -> float:
        return 0.25 * 9.81 * np.sin(2 * np.pi * 2.3 * (t - 0.5)) if t >= 0.5 else 0.0

    def rhs(t, y):
        u, v = y[:n], y[n:]
        return np.concatenate([v, -ground(t) - damping @ v - stiffness @ u])

    times = h * np.arange(len(history))
    exact = solve_ivp(rhs, (0.0, times[-1]), np.zeros(2 * n), t_eval=times, rtol=1e-9,
                      atol=1e-12, max_step=0.01).y[n - 1]
    peak = np.max(np.abs(exact))
    assert np.max(np.abs(history - exact)) < 1e-3 * peak
    assert metrics["peak_top_displacement_m"] == pytest.approx(peak, rel=1e-3)
    assert metrics["steps"] == len(history) - 1


def test_each_attempt_writes_its_own_partial_file(tmp_path, monkeypatch):
    """Two overlapping attempts of one case (a remote worker still running after Ctrl-C, and
    the re-run, which starts and finishes meanwhile) write different partial files, so
    neither can write into or stamp the other's file; the finished one is renamed into
    place. An attempt that starts once the case is done returns its record and runs
    nothing."""
    from cosim.batch import case as case_module

    given: list[Path] = []
    runner = case_module.resolve(RUNNER, "case runner")
    case = _case(**{"train.speed_kmh": 160})

    def noting(scenario_path, out):
        given.append(Path(out))
        if len(given) == 1:  # the re-run, while this first attempt runs
            assert run_case(case, PAPER, str(tmp_path), RUNNER, METRICS).status == COMPLETED
        return runner(scenario_path, out)

    monkeypatch.setattr(case_module, "resolve",
                        lambda ref, what: noting if what == "case runner"
                        else resolve(ref, what))
    first = run_case(case, PAPER, str(tmp_path), RUNNER, METRICS)
    assert first.status == COMPLETED
    assert len(given) == 2 and given[0] != given[1]
    assert run_case(case, PAPER, str(tmp_path), RUNNER, METRICS) == first
    assert len(given) == 2
    assert all(p.name.startswith(case.case_id) and p.name.endswith(".partial.h5")
               for p in given)
    assert SweepStore(tmp_path).result_path(case.case_id).is_file()
