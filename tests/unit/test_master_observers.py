"""Observers and the in-process subsystem: HDF5 flushing, diagnostics, a Python model."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.hdf5_recorder import HDF5Recorder, read_results
from cosim.master.inprocess import InProcessSubsystem
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder, Observer
from cosim.master.schemes import make_scheme
from cosim.master.system import ConnectionSpec
from cosim.master.testing.systems import OSCILLATOR_CONNECTIONS, oscillator_mocks
from cosim.master.variables import Variable, VariableType


class Snapshot(Observer):
    """Copies the results file at one step, as a crash at that moment would leave it."""

    def __init__(self, source, target, at_step: int) -> None:
        self.source, self.target, self.at_step = source, target, at_step

    def recorded(self, step, time, system, diagnostics) -> None:
        if step == self.at_step:
            shutil.copy(self.source, self.target)


def test_hdf5_file_is_readable_while_the_run_goes(tmp_path):
    """With flush_interval 0 (flush after every step) a copy taken after step 5 opens, holds
    the six times 0..5·H and says 'running'; the final file says 'completed'."""
    out, copy = tmp_path / "r.h5", tmp_path / "copy.h5"
    observers = [HDF5Recorder(out, flush_interval=0.0), Snapshot(out, copy, 5)]
    Execution(oscillator_mocks(), make_scheme("jacobi"), observers).run(0.1, 0.01)
    partial = read_results(copy)
    assert partial["status"] == "running"
    assert np.allclose(partial["time"], np.arange(6) * 0.01)
    final = read_results(out)
    assert final["status"] == "completed" and len(final["time"]) == 11


class FailingFinalFlush(HDF5Recorder):
    """A recorder whose flush at the end of the run fails, as on a full disk."""

    def finished(self, error) -> None:
        def flush() -> None:
            raise OSError("disk full (simulated)")

        self.flush = flush
        super().finished(error)


def test_hdf5_file_is_marked_failed_when_the_final_flush_fails(tmp_path):
    """A clean run whose last flush fails (rows still buffered): the flush's error reaches
    the caller and the file says 'failed' with that error, not 'completed'."""
    out = tmp_path / "r.h5"
    with pytest.raises(OSError, match="disk full"):
        Execution(oscillator_mocks(), make_scheme("jacobi"),
                  [FailingFinalFlush(out, flush_interval=1e9)]).run(0.1, 0.01)
    results = read_results(out)
    assert results["status"] == "failed"
    assert results["error"] == "final flush failed: disk full (simulated)"


def test_hdf5_file_keeps_the_run_error_when_the_final_flush_fails_too(tmp_path):
    """A run that failed and whose final flush fails too: 'failed', with the run's error
    first and the flush's after it."""
    out = tmp_path / "r.h5"
    recorder = FailingFinalFlush(out, flush_interval=1e9)
    recorder.started(oscillator_mocks(), 0.0, 0.01, 10)
    with pytest.raises(OSError, match="disk full"):
        recorder.finished(RuntimeError("the bridge diverged"))
    results = read_results(out)
    assert results["status"] == "failed"
    assert results["error"] == ("the bridge diverged; final flush failed: disk full "
                                "(simulated)")


def test_hdf5_matches_memory_and_records_diagnostics(tmp_path):
    """The HDF5 file holds the same values as memory (bit-identical) and one diagnostics row
    per step."""
    out = tmp_path / "r.h5"
    memory, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    scheme = make_scheme("jacobi", True)
    Execution(oscillator_mocks(), scheme, [HDF5Recorder(out), memory, diagnostics]).run(
        0.05, 0.01)
    results = read_results(out)
    assert np.array_equal(results["columns"]["left.x"], memory.values("left.x"))
    assert np.array_equal(results["iterations"], diagnostics.iterations)
    with h5py.File(out) as f:
        assert list(f["diagnostics/outcome"].asstr()[:]) == ["converged"] * 5
        assert np.all(f["diagnostics/seconds"][:] >= 0)
    assert diagnostics.seconds.shape == (5, 2)


class PythonHalfOscillator:
    """One half of the split oscillator as a plain Python process model (exact stepping with
    the held input), used to check the in-process adapter against the mock."""

    def __init__(self, x0: float) -> None:
        from cosim.master.testing.systems import K_MIDDLE, K_WALL

        self.variables = [Variable("u", 0, VariableType.REAL, "input", start=0.0),
                          Variable("x", 1, VariableType.REAL, "output", unit="m")]
        self.k, self.kc, self.x0 = K_WALL + K_MIDDLE, K_MIDDLE, x0

    def setup(self, start_time, start_values) -> None:
        self.state = np.array([self.x0, 0.0])

    def do_step(self, t, h, inputs, slopes) -> None:
        # x'' = −k x + kc u with u held: exact solution about the static offset kc·u/k
        w = np.sqrt(self.k)
        offset = self.kc * inputs["u"] / self.k
        x, v = self.state[0] - offset, self.state[1]
        self.state = np.array([offset + x * np.cos(w * h) + v / w * np.sin(w * h),
                               -x * w * np.sin(w * h) + v * np.cos(w * h)])

    def outputs(self):
        return {"x": self.state[0]}

    def get_state(self):
        return self.state

    def set_state(self, state) -> None:
        self.state = state


@pytest.mark.parametrize("implicit", [False, True])
def test_in_process_subsystem_reproduces_the_exact_mock(implicit):
    """The closed-form Python halves and the matrix-exponential mocks agree to 1e-12 m."""
    system = CoupledSystem([InProcessSubsystem(PythonHalfOscillator(1.0), "left"),
                            InProcessSubsystem(PythonHalfOscillator(0.0), "right")],
                           OSCILLATOR_CONNECTIONS)
    results = []
    for sys_ in (system, oscillator_mocks()):
        recorder = MemoryRecorder()
        Execution(sys_, make_scheme("jacobi", implicit), [recorder]).run(0.5, 0.01)
        results.append(recorder.values("left.x"))
    assert np.max(np.abs(results[0] - results[1])) < 1e-12


def test_record_patterns_limit_the_outputs_kept():
    """Only connected outputs and those matching the patterns are kept and recorded."""
    from cosim.master.mock import LinearMockSubsystem

    a = LinearMockSubsystem("a", [[-1.0]], [[1.0]], [[1.0], [2.0]], [[0.0], [0.0]], [1.0],
                            ["u"], ["y", "z"])
    b = LinearMockSubsystem("b", [[-1.0]], [[1.0]], [[1.0], [2.0]], [[0.0], [0.0]], [0.0],
                            ["u"], ["y", "z"])
    system = CoupledSystem([a, b], [ConnectionSpec("a", "y", "b", "u"),
                                    ConnectionSpec("b", "y", "a", "u")], record=["*.z"])
    assert system.output_names[VariableType.REAL] == ["a.y", "a.z", "b.y", "b.z"]
    system = CoupledSystem([a, b], [ConnectionSpec("a", "y", "b", "u"),
                                    ConnectionSpec("b", "y", "a", "u")], record=[])
    assert system.output_names[VariableType.REAL] == ["a.y", "b.y"]


def test_progress_bar_counts_macro_steps():
    """The tqdm bar ends at n_steps/n_steps (written to the stream given)."""
    import io

    from cosim.master.observers import ProgressBar

    stream = io.StringIO()
    Execution(oscillator_mocks(), make_scheme("jacobi"),
              [ProgressBar(file=stream, mininterval=0)]).run(0.1, 0.01)
    assert "10/10" in stream.getvalue()
