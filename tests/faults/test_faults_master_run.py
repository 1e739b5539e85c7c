"""Faults during a run: fmi2Error, fmi2Fatal, a slave raising in its step, NaN/inf outputs.

Every case runs the split two-mass oscillator (two instances of the C mass–spring FMU, or a
pythonfmu slave, or an in-process model) with a fault injected into instance ``right`` and an
HDF5 recorder. Each checks that the run stops with an error naming the instance, the call,
the time and (for outputs) the values, and that the results file opens, says ``failed`` and
holds exactly the steps before the fault, bit-identical to a run without the fault: nothing
accepted is lost and nothing after the fault is written.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from cosim.errors import SubsystemError
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.finiteness import NonFiniteOutputError, outputs_are_finite
from cosim.master.fmu import FmiCallError, FmuSubsystem
from cosim.master.hdf5_recorder import HDF5Recorder, read_results
from cosim.master.inprocess import InProcessSubsystem
from cosim.master.schemes import make_scheme
from cosim.master.system import ConnectionSpec
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.python_fmu import build_python_mass_fmu
from cosim.master.testing.systems import K_MIDDLE, K_WALL, OSCILLATOR_CONNECTIONS
from cosim.master.variables import Variable, VariableType

H = 0.1
STOP = 1.0
COMMON = {"m": 1.0, "k_wall": K_WALL, "k_couple": K_MIDDLE, "method": 1}


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def oscillator(fmu, faults: dict) -> CoupledSystem:
    """The split oscillator (backward-Euler C FMUs) with ``faults`` set on ``right``."""
    return CoupledSystem([FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right")],
                         OSCILLATOR_CONNECTIONS,
                         {"left": {**COMMON, "x0": 1.0}, "right": {**COMMON, **faults}})


def clean_run(fmu, tmp_path, scheme: str = "jacobi", implicit: bool = False) -> dict:
    out = tmp_path / "clean.h5"
    Execution(oscillator(fmu, {}), make_scheme(scheme, implicit),
              [HDF5Recorder(out)]).run(STOP, H)
    return read_results(out)


def failed_run(system, tmp_path, scheme="jacobi", implicit=False, error=SubsystemError):
    out = tmp_path / "failed.h5"
    with pytest.raises(error) as info:
        Execution(system, make_scheme(scheme, implicit), [HDF5Recorder(out)]).run(STOP, H)
    return info.value, read_results(out)


def assert_prefix_of_clean_run(partial: dict, clean: dict, n_times: int) -> None:
    """The failed file holds the first ``n_times`` rows of the clean run, bit for bit."""
    assert partial["status"] == "failed"
    assert len(partial["time"]) == n_times
    assert np.array_equal(partial["time"], clean["time"][:n_times])
    for name, values in partial["columns"].items():
        assert np.array_equal(values, clean["columns"][name][:n_times]), name
    assert len(partial["iterations"]) == n_times - 1


@pytest.mark.parametrize("implicit", [False, True])
def test_fmi2_error_stops_the_run_and_keeps_every_accepted_step(fmu, tmp_path, implicit):
    """The step from 0.3 s ends after fail_time = 0.35 s and returns fmi2Error: the error names
    right, fmi2DoStep, t = 0.3 s and the status; the file holds t = 0 … 0.3 s exactly as the
    clean run has them and records the message."""
    clean = clean_run(fmu, tmp_path, implicit=implicit)
    err, partial = failed_run(oscillator(fmu, {"fail_time": 0.35, "fail_status": 3}),
                              tmp_path, implicit=implicit, error=FmiCallError)
    assert (err.instance, err.call, err.status) == ("right", "fmi2DoStep", 3)
    assert err.time == pytest.approx(0.3)
    assert "right: fmi2DoStep failed at t = 0.3 s: returned fmi2Error" in str(err)
    assert "injected failure in the step from t = 0.3" in str(err)
    assert_prefix_of_clean_run(partial, clean, 4)
    assert str(err) == partial["error"]


@pytest.mark.parametrize("implicit", [False, True])
def test_fmi2_fatal_stops_the_run_and_no_fmi_call_follows(fmu, tmp_path, caplog, implicit):
    """After fmi2Fatal the FMU reports any further call of any FMI function through its logger
    ('... called after fmi2Fatal'); the run, its rollback clean-up (implicit: the saved states)
    and terminate make none, and the file is complete up to t = 0.3 s."""
    clean = clean_run(fmu, tmp_path, implicit=implicit)
    with caplog.at_level(logging.DEBUG, logger="cosim"):
        err, partial = failed_run(oscillator(fmu, {"fail_time": 0.35, "fail_status": 4}),
                                  tmp_path, implicit=implicit, error=FmiCallError)
    assert (err.instance, err.call, err.status) == ("right", "fmi2DoStep", 4)
    assert "returned fmi2Fatal" in str(err)
    assert "called after fmi2Fatal" not in caplog.text
    assert_prefix_of_clean_run(partial, clean, 4)


def test_the_after_fatal_detector_sees_a_violating_call(fmu, caplog):
    """Control for the previous test: a call made on purpose after fmi2Fatal is reported by
    the FMU, and the subsystem itself refuses further requests without calling the FMU."""
    system = oscillator(fmu, {"fail_time": 0.05, "fail_status": 4})
    right = system.subsystems[1]
    for sub in system.subsystems:
        sub.setup(0.0, None, system.start_values[sub.name])
        sub.initialize()
    with pytest.raises(FmiCallError, match="fmi2Fatal"):
        right.advance(0.0, H)
    with pytest.raises(SubsystemError, match="not called: the FMU returned fmi2Fatal"):
        right.save_state()
    with caplog.at_level(logging.DEBUG, logger="cosim"):
        right._fmu.dll.fmi2Terminate(right._c)  # the violation the master never makes
    assert "fmi2Terminate called after fmi2Fatal" in caplog.text
    for sub in system.subsystems:
        sub.terminate()


def test_python_slave_raising_in_its_step_is_named_with_the_exception(tmp_path):
    """The pythonfmu slave raises RuntimeError in the step ending after 0.25 s: pythonfmu
    turns it into fmi2Fatal; the error names the instance, fmi2DoStep, t = 0.2 s and carries
    the exception's text; the file holds t = 0, 0.1, 0.2 s with the backward-Euler values
    x_n of a free mass–spring (m = 1 kg, k = 4 N/m, x0 = 1 m), computed here."""
    fmu = build_python_mass_fmu()
    system = CoupledSystem([FmuSubsystem(fmu, "mass")], [],
                           {"mass": {"k_wall": 4.0, "x0": 1.0, "f_in": 0.0,
                                     "fail_time": 0.25}})
    err, partial = failed_run(system, tmp_path, error=FmiCallError)
    assert (err.instance, err.call, err.status) == ("mass", "fmi2DoStep", 4)
    assert err.time == pytest.approx(0.2)
    assert "RuntimeError" in str(err) and "injected failure in the step from t = 0.2 s" in str(err)
    assert partial["status"] == "failed" and np.allclose(partial["time"], [0.0, 0.1, 0.2])
    x, v, expected = 1.0, 0.0, [1.0]
    for _ in range(2):  # backward Euler: v1 = (v/h − k x/m)/(1/h + h k/m)
        v = (v / H - 4.0 * x) / (1.0 / H + H * 4.0)
        x += H * v
        expected.append(x)
    assert np.allclose(partial["columns"]["mass.x"], expected, rtol=0, atol=1e-14)


class FailingMass:
    """In-process model: a constant output that raises in the step ending after ``fail_at``."""

    def __init__(self, fail_at: float) -> None:
        self.variables = [Variable("u", 0, VariableType.REAL, "input", start=0.0),
                          Variable("x", 1, VariableType.REAL, "output", unit="m")]
        self.fail_at = fail_at

    def setup(self, start_time, start_values) -> None:
        self.x = 0.0

    def do_step(self, t, h, inputs, slopes) -> None:
        if t + h > self.fail_at:
            raise ZeroDivisionError("stiffness matrix singular")
        self.x = inputs["u"]

    def outputs(self):
        return {"x": self.x}


def test_in_process_model_raising_is_named_and_chained(fmu, tmp_path):
    """A Python process model raising ZeroDivisionError in the step from 0.2 s stops the run
    with a SubsystemError naming it, do_step and t = 0.2 s; the cause is chained; the file
    holds t = 0 … 0.2 s and in them the model's output equals the FMU's displacement it
    copies (x_model(t_n) = left.x(t_{n-1}) under the Jacobi scheme's held inputs)."""
    system = CoupledSystem(
        [FmuSubsystem(fmu, "left"), InProcessSubsystem(FailingMass(0.25), "model")],
        [ConnectionSpec("left", "x", "model", "u"), ConnectionSpec("model", "x", "left", "u")],
        {"left": {**COMMON, "x0": 1.0}})
    err, partial = failed_run(system, tmp_path)
    assert (err.instance, err.call) == ("model", "do_step")
    assert err.time == pytest.approx(0.2)
    assert isinstance(err.__cause__, ZeroDivisionError)
    assert "ZeroDivisionError: stiffness matrix singular" in partial["error"]
    left, model = partial["columns"]["left.x"], partial["columns"]["model.x"]
    assert len(partial["time"]) == 3 and np.array_equal(model[1:], left[:-1])


@pytest.mark.parametrize(("bad", "implicit"), [(np.nan, False), (np.inf, True),
                                               (-np.inf, False)])
def test_non_finite_output_stops_the_run_naming_the_variables(fmu, tmp_path, bad, implicit):
    """right's displacement becomes NaN/±inf at the end of the step to 0.3 s (and with it
    f_out = k·(x − u)): the error names right, fmi2GetReal, t = 0.3 s, both variables and
    their values; the file holds t = 0 … 0.2 s as the clean run has them."""
    clean = clean_run(fmu, tmp_path, implicit=implicit)
    err, partial = failed_run(oscillator(fmu, {"bad_time": 0.25, "bad_value": bad}),
                              tmp_path, implicit=implicit, error=NonFiniteOutputError)
    assert (err.instance, err.call) == ("right", "fmi2GetReal")
    assert err.time == pytest.approx(0.3)
    names = [n for n, _ in err.values]
    assert names == ["x", "f_out"]
    assert np.array_equal(np.array([v for _, v in err.values]), [bad, np.copysign(np.inf, bad)
                                                                 if np.isinf(bad) else bad],
                          equal_nan=True)
    assert f"x = {float(bad)!r}" in str(err)
    assert_prefix_of_clean_run(partial, clean, 3)


@pytest.mark.parametrize(("order", "others"), [
    (["right", "left"], ["left.x", "left.v", "left.f_out"]), (["left", "right"], [])])
def test_gauss_seidel_names_the_subsystem_that_produced_nan(fmu, tmp_path, order, others):
    """In a Gauss–Seidel sweep right's NaN reaches left's input when right goes first, so
    both hold NaN outputs; the error still names right (the first in the sweep) and lists
    left's outputs as reached through it. With left first, only right's outputs are NaN."""
    system = oscillator(fmu, {"bad_time": 0.25, "bad_value": np.nan})
    out = tmp_path / "gs.h5"
    with pytest.raises(NonFiniteOutputError) as info:
        Execution(system, make_scheme("gauss-seidel", order=order),
                  [HDF5Recorder(out)]).run(STOP, H)
    assert info.value.instance == "right"
    assert [n for n, _ in info.value.values] == ["x", "f_out"]
    assert info.value.others == others
    assert read_results(out)["status"] == "failed"


def test_finiteness_screen_agrees_with_isfinite_on_hard_cases():
    """The cheap screen (the sum finite) falls back to np.isfinite when the sum overflows:
    1.5e308 + 1.5e308 is not finite although both terms are; a single NaN, +inf or −inf
    among 40 entries is caught."""
    with np.errstate(over="ignore"):
        assert outputs_are_finite(np.array([1.5e308, 1.5e308, -3.0]))
    assert outputs_are_finite(np.zeros(0))
    for bad in (np.nan, np.inf, -np.inf):
        y = np.ones(40)
        y[17] = bad
        assert not outputs_are_finite(y)


class DivergingModel:
    """In-process model copying its input, whose output is +inf from the step ending after
    ``diverge_at`` on (an overflowing integrator that does not raise)."""

    def __init__(self, diverge_at: float) -> None:
        self.variables = [Variable("u", 0, VariableType.REAL, "input", start=0.0),
                          Variable("x", 1, VariableType.REAL, "output", unit="m")]
        self.diverge_at = diverge_at

    def setup(self, start_time, start_values) -> None:
        self.x = 0.0

    def do_step(self, t, h, inputs, slopes) -> None:
        self.x = np.inf if t + h > self.diverge_at else inputs["u"]

    def outputs(self):
        return {"x": self.x}


def test_in_process_infinite_output_is_named_with_get_outputs(fmu, tmp_path):
    """An in-process model returning +inf at t = 0.3 s: the error names it, get_outputs,
    t = 0.3 s and x = inf; the FMU's outputs are finite and not listed."""
    system = CoupledSystem(
        [FmuSubsystem(fmu, "left"), InProcessSubsystem(DivergingModel(0.25), "model")],
        [ConnectionSpec("left", "x", "model", "u"), ConnectionSpec("model", "x", "left", "u")],
        {"left": {**COMMON, "x0": 1.0}})
    err, partial = failed_run(system, tmp_path, error=NonFiniteOutputError)
    assert (err.instance, err.call, err.values, err.others) == ("model", "get_outputs",
                                                                [("x", np.inf)], [])
    assert err.time == pytest.approx(0.3)
    assert "model: get_outputs failed at t = 0.3 s: returned non-finite output x = inf" in str(
        err)
    assert len(partial["time"]) == 3 and np.all(np.isfinite(partial["columns"]["model.x"]))
