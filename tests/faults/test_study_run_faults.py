"""Faults inside a study run (``cosim run``): a vehicle step raising, a bridge output becoming
NaN, coupling non-convergence with policy ``raise``, and a vehicle step raising in the
monolithic solver.

The project's FMUs are pythonfmu slaves running in this process on the installed physics
packages, so patching ``VehicleModel.step`` or ``PreparedStep.run`` (the bridge's compiled
step with its forces, which the bridge slave's step and ``BridgeModel.step_packed`` take)
reaches them
(the error naming the injected time and value shows it did). Each case runs through the
command line: exit status 2, the error as one paragraph on standard error naming the
instance, the call, the time and the values; the run file opens with ``status = failed``
and the error, and holds exactly the samples before the fault, equal bit for bit to a clean
run's.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from study_fault_scenario import ENTRY_TIME_S, STEP_S, assert_prefix_of, cli_arguments

from bridge_fmu.model import PreparedStep
from cosim.cli import main
from cosim.results import RunFile
from vehicle_fmu.model import VehicleModel, VehicleStepError

FAULT_TIME_S = 0.5
"""Run-clock time of the end of the first step that fails [s] (before any loss of contact)."""


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """Per solver, the run file of the scenario without a fault."""
    folder = tmp_path_factory.mktemp("clean")
    out = {}
    for solver in ("cosim", "monolithic"):
        out[solver] = folder / f"{solver}.h5"
        assert main(cli_arguments(out[solver], solver__kind=solver)) == 0
    return out


def _failing_run(path, capsys, **overrides) -> str:
    """Run the scenario through ``cosim run``; the error paragraph it printed."""
    capsys.readouterr()
    assert main(cli_arguments(path, **overrides)) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("cosim run: error: ")]
    assert len(lines) == 1, err
    with RunFile(path) as run:
        assert run.status == "failed"
        assert lines[0].endswith(str(run.attr("error")).split(": ", 1)[1])
    return lines[0]


def _samples_before(path, clean_path, fault_time_s: float) -> None:
    """The failed file holds exactly the clean run's samples before ``fault_time_s`` (run
    clock), bit for bit."""
    with RunFile(clean_path) as run:
        expected = int(np.count_nonzero(run.time + ENTRY_TIME_S < fault_time_s - STEP_S / 2))
    assert assert_prefix_of(path, clean_path) == expected


def _vehicle_failing_from(monkeypatch, fault_time_s: float) -> None:
    original = VehicleModel.step

    def step(self, state, h, *args, **kwargs):
        t_end = state.t + h
        if t_end > fault_time_s - h / 2:
            raise VehicleStepError(t_end, "increment", 12.5)
        return original(self, state, h, *args, **kwargs)

    monkeypatch.setattr(VehicleModel, "step", step)


def test_vehicle_fmu_raising_in_its_step(tmp_path, capsys, monkeypatch, clean):
    """The vehicle physics raises in the step ending at t = 0.5 s: the slave logs the
    exception and rejects the step (its ``do_step`` returns false, which pythonfmu reports as
    fmi2Discard; retries are off here, ``solver.retry_min_step_s = 0``: the retry is
    ``test_study_retry.py``'s), and the master names the instance
    (vehicle_01), the call (fmi2DoStep), the step start 0.49 s and the physics' message with
    its value."""
    _vehicle_failing_from(monkeypatch, FAULT_TIME_S)
    path = tmp_path / "vehicle.h5"
    line = _failing_run(path, capsys, solver__retry_min_step_s=0)
    assert line == ("cosim run: error: vehicle_01: fmi2DoStep failed at t = 0.49 s: returned "
                    "fmi2Discard (t = 0.49 s: vehicle step to t = 0.5 s did not converge: "
                    "increment 1.250e+01)")
    _samples_before(path, clean["cosim"], FAULT_TIME_S)


def test_bridge_output_becoming_nan(tmp_path, capsys, monkeypatch, clean):
    """From the step ending at t = 0.5 s the bridge returns NaN rail displacements at the
    loaded contact points: the master names the bridge, the call (fmi2GetReal), the time of
    the outputs (the step's end) and every non-finite variable with its value, here the
    slots of the wheels the clean run has on the bridge at that time."""
    original = PreparedStep.run  # the bridge FMU's step with its forces

    def run(self, forces):
        new, rail, packed = original(self, forces)
        if self.t_end > FAULT_TIME_S - STEP_S / 2:
            packed = packed.copy()  # the rail motion as the FMU's outputs lie
            packed[np.asarray(self._active) != 0, 0:2] = np.nan  # u_y, u_z at the active points
        return new, rail, packed

    monkeypatch.setattr(PreparedStep, "run", run)
    with RunFile(clean["cosim"]) as run:
        at_fault = np.argmin(np.abs(run.time + ENTRY_TIME_S - FAULT_TIME_S))
        loaded = np.flatnonzero(run.signal("vehicle_01/on_bridge")[at_fault]) + 1
    assert loaded.size
    values = ", ".join(f"contact[{i}].u{c} = nan" for i in loaded for c in "yz")
    path = tmp_path / "bridge.h5"
    line = _failing_run(path, capsys)
    assert line == ("cosim run: error: bridge: fmi2GetReal failed at t = 0.5 s: returned "
                    f"non-finite outputs {values}")
    _samples_before(path, clean["cosim"], FAULT_TIME_S)


def test_coupling_nonconvergence_with_policy_raise(tmp_path, capsys, clean):
    """With ``solver.max_iterations = 3`` and ``on_nonconvergence = "raise"`` the first
    macro step the clean run needed more than three iterations for stops the run, naming the
    step, its end time, the iterations and the residual (above the tolerance 1e-6); the steps
    before converged exactly as in the clean run."""
    with RunFile(clean["cosim"]) as run:
        iterations = run.signal("coupling/iterations")
        failing = int(np.argmax(iterations > 3))
        t_fail = run.time[failing] + ENTRY_TIME_S
    assert failing > 1, "the clean run should need more than 3 iterations somewhere"
    path = tmp_path / "diverged.h5"
    line = _failing_run(path, capsys, solver__max_iterations=3,
                        solver__on_nonconvergence="raise")
    pattern = (rf"cosim run: error: coupling did not converge at step {failing} "
               rf"\(t = {t_fail:.6g} s\) after 3 iterations; residual (\S+)$")
    match = re.match(pattern, line)
    assert match, line
    assert float(match.group(1)) > 1e-6  # above the scenario's tolerance
    _samples_before(path, clean["cosim"], t_fail)


def test_monolithic_vehicle_step_raising(tmp_path, capsys, monkeypatch, clean):
    """The same vehicle failure under the monolithic solver (retries off): a SubsystemError
    naming the vehicle instance (vehicle_01), the call (step), the end-of-step time and the
    physics' message; the samples before are the clean monolithic run's."""
    _vehicle_failing_from(monkeypatch, FAULT_TIME_S)
    path = tmp_path / "mono.h5"
    line = _failing_run(path, capsys, solver__kind="monolithic", solver__retry_min_step_s=0)
    assert line == ("cosim run: error: vehicle_01: step failed at t = 0.5 s: VehicleStepError: "
                    "vehicle step to t = 0.5 s did not converge: increment 1.250e+01")
    _samples_before(path, clean["monolithic"], FAULT_TIME_S)
