"""A step an FMU rejects (fmi2Discard) is retried with halved steps, and the retry recorded.

The C mass–spring FMU discards every step that ends in (fail_time, fail_until] and is longer
than max_step. With fail_time = 0.25 s, fail_until = 0.3 s and max_step = 0.025 s, the macro
step 0.2 → 0.3 s (H = 0.1 s) is discarded; its first half 0.2 → 0.25 s ends before the
window and is accepted; its second half 0.25 → 0.3 s (0.05 s) is discarded again and taken as
two quarters of 0.025 s. The run then goes on with H. Checks against independent
calculations on that non-uniform grid; the refusals (no rollback, below the minimum step)
give a clear error and a complete partial file.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmuSubsystem, StepDiscardedError
from cosim.master.hdf5_recorder import HDF5Recorder, read_results
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.retry import DiscardNotRetriedError, DiscardRetry
from cosim.master.schemes import make_scheme
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.systems import (
    K_MIDDLE,
    K_WALL,
    OSCILLATOR_CONNECTIONS,
    STIFF_MASSES,
    STIFF_WALLS,
    stiff_split_fmus,
)
from cosim.master.variables import VariableType

H = 0.1
STOP = 0.5
WINDOW = {"fail_time": 0.25, "fail_until": 0.3, "max_step": 0.025, "fail_status": 2}
RETRIED_GRID = [0.1, 0.1, 0.05, 0.025, 0.025, 0.1, 0.1]
"""Step sizes [s] actually taken from 0 to 0.5 s."""
K_PENALTY = 1e4
REAL = VariableType.REAL


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


@pytest.fixture(scope="module")
def stateless_fmu():
    return build_mass_spring_fmu(can_get_and_set_state=False)


def monolithic_backward_euler(steps, x0=(1.0, 0.0)) -> np.ndarray:
    """Backward Euler of the stiff pair over the given step sizes; displacements per step."""
    (k1, k2) = STIFF_WALLS
    M = np.diag(STIFF_MASSES)
    K = np.array([[k1 + K_PENALTY, -K_PENALTY], [-K_PENALTY, k2 + K_PENALTY]])
    x, v = np.array(x0, dtype=float), np.zeros(2)
    out = [x.copy()]
    for h in steps:
        v = np.linalg.solve(M / h + h * K, M @ v / h - K @ x)
        x = x + h * v
        out.append(x.copy())
    return np.array(out)


def with_window(system: CoupledSystem, instance: str) -> CoupledSystem:
    system.start_values[instance].update(WINDOW)
    return system


def test_implicit_retry_matches_monolithic_backward_euler_on_the_retried_grid(fmu, tmp_path):
    """Implicit Jacobi with IQN-ILS, converged to 1e-12, equals monolithic backward Euler on
    the grid 0.1, 0.1, 0.05, 0.025, 0.025, 0.1, 0.1 s (a converged implicit co-simulation is
    the monolithic discrete solution; bound 1e-8 m as for the uniform grid), at the macro
    times 0 … 0.5 s, which alone are recorded. The two rejected attempts are in the
    diagnostics and in the file: (step 3, 0.2 s, 0.1 s) and (step 3, 0.25 s, 0.05 s), by
    penalty; step 3 was taken in 3 pieces."""
    system = with_window(stiff_split_fmus(fmu, K_PENALTY), "penalty")
    scheme = make_scheme("jacobi", implicit=True, acceleration=make_acceleration("iqn-ils"),
                         measures=[ConvergenceMeasure("absolute", 1e-12, "mass.f_in", 1e4),
                                   ConvergenceMeasure("absolute", 1e-12, "penalty.u", 1.0)],
                         max_iterations=200)
    out = tmp_path / "retried.h5"
    memory, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    Execution(system, scheme, [memory, diagnostics, HDF5Recorder(out)],
              discard=DiscardRetry(min_step_size=0.01)).run(STOP, H)
    assert np.allclose(memory.time, np.arange(6) * H, rtol=0, atol=1e-15)
    reference = monolithic_backward_euler(RETRIED_GRID)[[0, 1, 2, 5, 6, 7]]
    cosim = np.column_stack([memory.values("mass.x"), memory.values("penalty.x")])
    assert np.max(np.abs(cosim - reference)) < 1e-8
    uniform = monolithic_backward_euler([H] * 5)
    assert np.max(np.abs(cosim - uniform)) > 1e-4  # the retried grid is visible in the result
    expected = [(3, 0.2, 0.1, "penalty"), (3, 0.25, 0.05, "penalty")]
    for got, want in zip(diagnostics.retries, expected, strict=True):
        assert got[0] == want[0] and got[3] == want[3]
        assert got[1:3] == pytest.approx(want[1:3], abs=1e-15)
    assert [d.substeps for d in diagnostics.steps] == [1, 1, 3, 1, 1]
    assert all(d.converged for d in diagnostics.steps)
    results = read_results(out)
    assert results["status"] == "completed"
    assert [(s, name) for s, _, _, name in results["retries"]] == [(3, "penalty")] * 2
    assert np.allclose([r[1:3] for r in results["retries"]], [(0.2, 0.1), (0.25, 0.05)])


def reference_explicit_jacobi(fmu, steps) -> np.ndarray:
    """Explicit Jacobi of the split oscillator written out step by step on ``steps``: each
    half gets the other's displacement at the step start and steps by itself. Returns the
    displacements (left, right) [m] at the start and after every step."""
    subs = [FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right")]
    system = oscillator(subs, {})
    y = system.outputs[REAL]
    where = [system.output_names[REAL].index(f"{n}.x") for n in ("left", "right")]
    for sub in subs:
        sub.setup(0.0, None, system.start_values[sub.name])
        sub.initialize()
        sub.get_outputs()
    starts = np.concatenate([[0.0], np.cumsum(steps)])
    xs = [y[where].copy()]
    for t, h in zip(starts, steps, strict=False):
        x_left, x_right = xs[-1]
        for sub, u in zip(subs, (x_right, x_left), strict=True):
            sub.inputs.values[REAL][:] = u
            sub.advance(t, h)
        xs.append(y[where].copy())
    for sub in subs:
        sub.terminate()
    return np.array(xs)


def oscillator(subs, faults) -> CoupledSystem:
    common = {"m": 1.0, "k_wall": K_WALL, "k_couple": K_MIDDLE, "method": 1}
    return CoupledSystem(subs, OSCILLATOR_CONNECTIONS,
                         {"left": {**common, "x0": 1.0}, "right": {**common, **faults}})


class FlagRecordingFmu(FmuSubsystem):
    """An FMU subsystem that records the ``noSetFMUStatePriorToCurrentPoint`` argument of
    every ``fmi2DoStep`` call it makes (through the hot-path closure or ``do_step``)."""

    def __init__(self, path, name: str) -> None:
        super().__init__(path, name)
        self.no_set_prior: list[int] = []

    def _function(self, name: str):
        function = super()._function(name)
        if name != "fmi2DoStep":
            return function

        def do_step(c, t, h, no_set_prior):
            self.no_set_prior.append(int(no_set_prior))
            return function(c, t, h, no_set_prior)

        return do_step


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_explicit_retry_with_rollback_matches_jacobi_written_out(fmu, scheme):
    """Explicit Jacobi (Gauss–Seidel: only the flags), both FMUs able to roll back: the
    retried run equals explicit Jacobi written out by hand on the retried grid (the same FMU
    arithmetic, so to 1e-14 m) at the macro times; every fmi2DoStep of either FMU, the
    retried pieces included, receives noSetFMUStatePriorToCurrentPoint = fmi2False (states
    before the current step may be restored)."""
    subs = [FlagRecordingFmu(fmu, "left"), FlagRecordingFmu(fmu, "right")]
    memory, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    Execution(oscillator(subs, WINDOW), make_scheme(scheme), [memory, diagnostics],
              discard=DiscardRetry(min_step_size=0.01)).run(STOP, H)
    # per FMU (left is stepped before right rejects): 2 steps, then step 3 as the rejected
    # 0.1 s, the accepted first half, the rejected second half and its two quarters, then 2
    for sub in subs:
        assert len(sub.no_set_prior) == 9
        assert set(sub.no_set_prior) == {0}, (sub.name, sub.no_set_prior)
    if scheme != "jacobi":
        return
    reference = reference_explicit_jacobi(fmu, RETRIED_GRID)[[0, 1, 2, 5, 6, 7]]
    cosim = np.column_stack([memory.values("left.x"), memory.values("right.x")])
    assert np.max(np.abs(cosim - reference)) < 1e-14
    assert [(s, name) for s, _, _, name in diagnostics.retries] == [(3, "right")] * 2
    assert [d.outcome for d in diagnostics.steps] == ["explicit"] * 5


def test_explicit_scheme_without_rollback_refuses_the_retry_clearly(stateless_fmu, tmp_path):
    """FMUs without canGetAndSetFMUstate: the rejected step cannot be undone under an
    explicit scheme; the error names right, fmi2DoStep, t = 0.2 s, fmi2Discard and the
    reason; the file holds t = 0 … 0.2 s and says 'failed'."""
    subs = [FmuSubsystem(stateless_fmu, "left"), FmuSubsystem(stateless_fmu, "right")]
    out = tmp_path / "refused.h5"
    with pytest.raises(DiscardNotRetriedError) as info:
        Execution(oscillator(subs, WINDOW), make_scheme("jacobi"), [HDF5Recorder(out)],
                  discard=DiscardRetry(min_step_size=0.01)).run(STOP, H)
    text = str(info.value)
    assert "right: fmi2DoStep failed at t = 0.2 s: returned fmi2Discard" in text
    assert ("not retried: the explicit scheme cannot return 'left', 'right' to the step "
            "start (canGetAndSetFMUstate is false)") in text
    assert isinstance(info.value.cause, StepDiscardedError)
    results = read_results(out)
    assert results["status"] == "failed" and results["error"] == text
    assert np.allclose(results["time"], [0.0, 0.1, 0.2])


def test_retry_stops_at_the_minimum_step_size(fmu, tmp_path):
    """With max_step = 0.01 s and a minimum of 0.05 s: the step of 0.1 s from 0.2 s is
    discarded, its first half (to 0.25 s, before the window) accepted, its second half of
    0.05 s from 0.25 s discarded, and a quarter, 0.025 s, is below the minimum: the error
    says so, naming right at t = 0.25 s; nothing of the abandoned macro step is recorded, and
    the accepted steps are those of a run without faults."""
    faults = {**WINDOW, "max_step": 0.01}
    out = tmp_path / "minimum.h5"
    with pytest.raises(DiscardNotRetriedError) as info:
        Execution(oscillator([FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right")], faults),
                  make_scheme("jacobi", implicit=True), [HDF5Recorder(out)],
                  discard=DiscardRetry(min_step_size=0.05)).run(STOP, H)
    assert info.value.instance == "right" and info.value.time == pytest.approx(0.25)
    assert "half the step, 0.025 s, is below the minimum step size 0.05 s" in str(info.value)
    clean = MemoryRecorder()
    Execution(oscillator([FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right")], {}),
              make_scheme("jacobi", implicit=True), [clean]).run(STOP, H)
    results = read_results(out)
    assert results["status"] == "failed" and len(results["time"]) == 3
    assert np.array_equal(results["columns"]["left.x"], clean.values("left.x")[:3])


def test_without_a_retry_policy_a_discard_stops_the_run(fmu):
    """The default (no DiscardRetry) keeps the plain behaviour: the StepDiscardedError of the
    FMU, naming right at the step start 0.2 s."""
    with pytest.raises(StepDiscardedError) as info:
        Execution(oscillator([FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right")], WINDOW),
                  make_scheme("jacobi")).run(STOP, H)
    assert type(info.value) is StepDiscardedError
    assert info.value.time == pytest.approx(0.2)


def test_min_step_size_must_be_positive():
    """A retry policy without a positive minimum step is refused when it is made."""
    from cosim.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="min_step_size 0 must be positive"):
        DiscardRetry(min_step_size=0)


def test_simulate_command_retries_a_discarded_step_with_min_step(tmp_path, fmu):
    """`cosim simulate --min-step` passes the retry policy: the run that stops on the
    discarded step without it completes with it, on the retried grid, and the file records
    both rejected attempts (from 0.2 s over 0.1 s, from 0.25 s over 0.05 s)."""
    from cosim.cli import main

    system = tmp_path / "discarding.toml"
    start = ", ".join(f"{k} = {v}" for k, v in WINDOW.items())
    system.write_text(f"""
name = "discarding"
[[component]]
name = "left"
fmu = "{fmu}"
start = {{ x0 = 1.0, k_couple = 2.0 }}
[[component]]
name = "right"
fmu = "{fmu}"
start = {{ k_couple = 2.0, {start} }}
[[connection]]
from = "left.x"
to = "right.u"
[[connection]]
from = "right.x"
to = "left.u"
""")
    base = ["simulate", str(system), "--stop", str(STOP), "--step", str(H), "--implicit",
            "--acceleration", "iqn-ils", "--no-progress"]
    assert main([*base, "-o", str(tmp_path / "stopped.h5")]) == 2
    out = tmp_path / "retried.h5"
    assert main([*base, "--min-step", "0.01", "-o", str(out)]) == 0
    results = read_results(out)
    assert results["status"] == "completed"
    np.testing.assert_allclose(results["time"], np.arange(0.0, STOP + 1e-9, H), atol=1e-12)
    rejected = [r[1:3] for r in results["retries"]]
    np.testing.assert_allclose(rejected, [(0.2, 0.1), (0.25, 0.05)], atol=1e-12)
