"""FMI 3.0 co-simulation FMUs through the master.

The FMI 3.0 mass–spring FMU (``fmus/test_fmus/mass_spring3.c``) repeats the arithmetic of the
FMI 2.0 one operation for operation, so any run with FMI 3.0 FMUs in place of FMI 2.0 ones
must give the same numbers; the tolerance 1e-13 m allows only for the last bits of the
floating-point sums (the states are O(1) m, double precision 2.2e-16). That the common result
is the physics and not a shared mistake is checked against the oscillator's exact solution
(systems.py): with the inputs held over a step the coupling is first order, so the maximum
error over 1 s must halve when the macro step halves; the band 1.8–2.25 on the ratio leaves
room for the O(H²) remainder at H = 0.01 s (measured: 1.99–2.04).
"""

from __future__ import annotations

import re
import zipfile

import h5py
import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import SubsystemError
from cosim.master.acceleration import make_acceleration
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.extraction import SUPPORTED_VERSIONS, FmuRefusedError, inspect_fmu
from cosim.master.fmu import FmuSubsystem, StepDiscardedError
from cosim.master.fmu3 import (
    Fmi3CallError,
    Fmi3StepDiscardedError,
    Fmu3Subsystem,
    TerminationRequestedError,
)
from cosim.master.hdf5_recorder import read_results
from cosim.master.loading import fmu_subsystem
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.retry import DiscardRetry
from cosim.master.schemes import make_scheme
from cosim.master.subsystem import IOBinding
from cosim.master.system import ConnectionSpec
from cosim.master.testing.cfmu import (
    MASS_SPRING3_ID,
    build_mass_spring3_fmu,
    build_mass_spring_fmu,
)
from cosim.master.testing.systems import (
    K_MIDDLE,
    K_WALL,
    OSCILLATOR_CONNECTIONS,
    failing_pair_file,
    oscillator_exact,
)
from cosim.master.variables import VariableType

ROUND_OFF = 1e-13
COMMON = {"m": 1.0, "k_wall": K_WALL, "k_couple": K_MIDDLE, "method": 0, "n_substeps": 20}


@pytest.fixture(scope="module")
def fmus():
    return build_mass_spring_fmu(), build_mass_spring3_fmu()


def oscillator(left, right, connections=OSCILLATOR_CONNECTIONS) -> CoupledSystem:
    return CoupledSystem([fmu_subsystem(left, "left"), fmu_subsystem(right, "right")],
                         connections,
                         {"left": {**COMMON, "x0": 1.0}, "right": {**COMMON, "x0": 0.0}})


def largest_difference(new: MemoryRecorder, old: MemoryRecorder) -> float:
    """Largest difference between the runs over the FMI 2.0 run's columns; the FMI 3.0 FMU
    records only its Int64 ``counter64`` in addition."""
    extra = {c.split(".", 1)[1] for c in new.columns if c not in old.columns}
    assert extra <= {"counter64"}
    return max(np.max(np.abs(new.values(c) - old.values(c))) for c in old.columns)


def run(system, scheme, stop=1.0, step=0.01) -> MemoryRecorder:
    recorder = MemoryRecorder()
    Execution(system, scheme, [recorder]).run(stop, step)
    return recorder


SCHEMES = {
    "explicit-jacobi": lambda: make_scheme("jacobi"),
    "explicit-gauss-seidel": lambda: make_scheme("gauss-seidel"),
    "implicit-jacobi-iqn": lambda: make_scheme("jacobi", True,
                                               acceleration=make_acceleration("iqn-ils")),
    "implicit-gauss-seidel-newton": lambda: make_scheme(
        "gauss-seidel", True, acceleration=make_acceleration("newton")),
}


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_fmi3_oscillator_equals_the_fmi2_run(fmus, scheme):
    """Both halves as FMI 3.0 FMUs: the same displacements as the FMI 2.0 pair to round-off,
    under explicit and implicit schemes (Newton uses fmi3GetDirectionalDerivative), and
    converging to the exact solution at first order (bounds in the module docstring)."""
    fmi2, fmi3 = fmus
    subs = oscillator(fmi3, fmi3).subsystems
    assert all(isinstance(s, Fmu3Subsystem) for s in subs)
    new = run(oscillator(fmi3, fmi3), SCHEMES[scheme]())
    old = run(oscillator(fmi2, fmi2), SCHEMES[scheme]())
    assert largest_difference(new, old) <= ROUND_OFF
    errors = []
    for recorder in (new, run(oscillator(fmi3, fmi3), SCHEMES[scheme](), step=0.005)):
        u1, u2 = oscillator_exact(np.asarray(recorder.time))
        errors.append(max(np.max(np.abs(recorder.values("left.x") - u1)),
                          np.max(np.abs(recorder.values("right.x") - u2))))
    assert 1.8 < errors[0] / errors[1] < 2.25


def test_mixed_fmi2_fmi3_system_with_integer_and_boolean_connections(fmus):
    """Left FMI 2.0, right FMI 3.0, coupled by Real, Int32 (left.counter → right.tag_in),
    Int64 (right.counter64 → left.tag_in) and Boolean (left.x_positive → right.flag_in)
    connections, implicit Jacobi with IQN-ILS: every column equals the all-FMI 2.0 run (where
    right.counter takes the Int64's place) to round-off, and the pass-through outputs are what
    was sent: tag_out = the sender's step count (Jacobi: outputs at the step start), flag_out =
    left.x > 0."""
    fmi2, fmi3 = fmus
    sent = (ConnectionSpec("left", "counter", "right", "tag_in"),
            ConnectionSpec("left", "x_positive", "right", "flag_in"))
    scheme = lambda: make_scheme("jacobi", True, acceleration=make_acceleration("iqn-ils"))  # noqa: E731
    mixed_system = oscillator(fmi2, fmi3, OSCILLATOR_CONNECTIONS + sent + (
        ConnectionSpec("right", "counter64", "left", "tag_in"),))
    assert [type(s) for s in mixed_system.subsystems] == [FmuSubsystem, Fmu3Subsystem]
    mixed = run(mixed_system, scheme(), stop=0.5)
    reference = run(oscillator(fmi2, fmi2, OSCILLATOR_CONNECTIONS + sent + (
        ConnectionSpec("right", "counter", "left", "tag_in"),)), scheme(), stop=0.5)
    assert largest_difference(mixed, reference) <= ROUND_OFF
    steps = np.arange(len(mixed.time))
    assert np.array_equal(mixed.values("right.counter64"), steps)
    for receiver in ("left", "right"):
        assert np.array_equal(mixed.values(f"{receiver}.tag_out")[1:], steps[1:])
    assert np.array_equal(mixed.values("right.flag_out")[1:],
                          (mixed.values("left.x")[1:] > 0).astype(float))


def test_discarded_fmi3_steps_are_retried_like_fmi2_ones(fmus):
    """The right half discards steps longer than 0.025 s ending in (0.25, 0.3] s (the window
    of the FMI 2.0 retry test): with DiscardRetry the implicit run goes through on the grid
    0.1, 0.1, 0.05, 0.025, 0.025, 0.1 s, with the same results as the FMI 2.0 pair with the
    same window (round-off bound of the module docstring) and the same two rejected attempts."""
    window = {"fail_time": 0.25, "fail_until": 0.3, "max_step": 0.025, "fail_status": 2}
    results = []
    for fmu in fmus:
        system = oscillator(fmu, fmu)
        system.start_values["right"].update(window)
        recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
        scheme = make_scheme("jacobi", True, acceleration=make_acceleration("iqn-ils"))
        Execution(system, scheme, [recorder, diagnostics],
                  discard=DiscardRetry(0.01)).run(0.6, 0.1)
        rejected = [(step.step, retry) for step in diagnostics.steps
                    for retry in step.retries]
        results.append((recorder, rejected))
    (new, new_rejected), (old, old_rejected) = results[1], results[0]
    assert largest_difference(new, old) <= ROUND_OFF
    assert new_rejected == old_rejected
    assert [(t, h, who) for _, (t, h, who) in new_rejected] == [
        (pytest.approx(0.2), pytest.approx(0.1), "right"),
        (pytest.approx(0.25), pytest.approx(0.05), "right")]


def _started(fmu, name: str, start: dict) -> Fmu3Subsystem:
    sub = Fmu3Subsystem(fmu, name)
    inputs, outputs = IOBinding.empty(), IOBinding.empty()
    inputs.names[VariableType.REAL] = ["u"]
    inputs.values[VariableType.REAL] = np.zeros(1)
    outputs.names[VariableType.REAL] = ["x", "v", "f_out"]
    outputs.values[VariableType.REAL] = np.zeros(3)
    outputs.names[VariableType.BOOLEAN] = ["x_positive"]
    outputs.values[VariableType.BOOLEAN] = np.zeros(1, dtype=np.int32)
    sub.bind(inputs, outputs)
    sub.setup(0.0, None, start)
    sub.initialize()
    return sub


def test_rollback_restores_the_fmi3_state_bitwise(fmus):
    """save, three steps, restore, the same three steps: bitwise the same outputs (Float64
    and Boolean), and the FMU had moved in between (so the restore did something). After
    terminate the instance refuses to step instead of calling into the freed library."""
    sub = _started(fmus[1], "solo", {**COMMON, "x0": 1.0})
    sub.expect_rollback(True)
    real, flag = sub.outputs.values[VariableType.REAL], sub.outputs.values[VariableType.BOOLEAN]

    def three_steps() -> np.ndarray:
        rows = []
        for k in range(3):
            sub.inputs.values[VariableType.REAL][:] = 0.1 * k
            sub.advance(0.2 + 0.05 * k, 0.05)
            rows.append(np.concatenate([real, flag]))
        return np.array(rows)

    sub.advance(0.0, 0.2)
    index = sub.save_state()
    at_save = real.copy()
    first = three_steps()
    sub.restore_state(index)
    second = three_steps()
    sub.release_state(index)
    sub.terminate()
    with pytest.raises(SubsystemError, match="terminated"):
        sub.advance(0.35, 0.05)
    assert np.array_equal(first, second)
    assert not np.array_equal(first[-1, :3], at_save)
    assert set(np.unique(first[:, -1])) <= {0.0, 1.0}


def test_directional_derivatives_equal_the_fmi2_ones(fmus):
    """Backward Euler, one step: the output–input Jacobian of the FMI 3.0 FMU equals the FMI
    2.0 FMU's and the closed form dx1/du = h²·k_c / (m + h·c + h²·(k_w + k_c))."""
    fmi2, fmi3 = fmus
    start = {**COMMON, "method": 1, "x0": 0.3}
    sub3 = _started(fmi3, "new", start)
    sub2 = FmuSubsystem(fmi2, "old")
    sub2.bind(sub3.inputs, IOBinding({t: list(n) for t, n in sub3.outputs.names.items()},
                                     {t: v.copy() for t, v in sub3.outputs.values.items()}))
    sub2.setup(0.0, None, start)
    sub2.initialize()
    h = 0.01
    for sub in (sub3, sub2):
        sub.advance(0.0, h)
    assert sub3.capabilities.provides_directional_derivatives
    jac3, jac2 = sub3.output_input_jacobian(), sub2.output_input_jacobian()
    for sub in (sub3, sub2):
        sub.terminate()
    dx_du = h**2 * K_MIDDLE / (1.0 + h**2 * (K_WALL + K_MIDDLE))
    assert np.max(np.abs(jac3 - jac2)) <= ROUND_OFF * K_MIDDLE
    assert jac3[0, 0] == pytest.approx(dx_du, rel=1e-12)


def _rewrite(source, target, xml=None, rename=None):
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml" and xml is not None:
                data = xml(data.decode()).encode()
            name = rename(item.filename) if rename else item.filename
            dst.writestr(name, data)
    return target


@pytest.mark.parametrize(("case", "reason"), [
    ("me_only", "model exchange only"),
    ("fmi1", "FMI version 1.0 is not supported"),
    ("fmi2_folder", "no binary for this platform (x86_64-linux)"),
])
def test_unusable_fmi3_fmus_are_refused_with_the_reason(tmp_path, fmus, case, reason):
    """An FMI 3.0 model-exchange-only FMU, an FMI 1.0 one and an FMI 3.0 FMU whose binary
    sits in the FMI 2.0 folder ``linux64`` are refused, each with its reason."""
    target = tmp_path / f"{case}.fmu"
    if case == "me_only":
        _rewrite(fmus[1], target, xml=lambda s: s.replace("<CoSimulation", "<ModelExchange"))
    elif case == "fmi1":
        _rewrite(fmus[1], target, xml=lambda s: s.replace('fmiVersion="3.0"',
                                                          'fmiVersion="1.0"'))
    else:
        _rewrite(fmus[1], target, rename=lambda n: n.replace("x86_64-linux", "linux64"))
    with pytest.raises(FmuRefusedError, match=re.escape(reason)):
        inspect_fmu(target, SUPPORTED_VERSIONS)
    with pytest.raises(FmuRefusedError, match=re.escape(reason)):
        fmu_subsystem(target, "refused")
    if case == "fmi2_folder":
        with zipfile.ZipFile(target) as archive:
            assert f"binaries/linux64/{MASS_SPRING3_ID}.so" in archive.namelist()


def test_each_subsystem_class_refuses_the_other_fmi_version(fmus):
    """FmuSubsystem takes FMI 2.0 only and Fmu3Subsystem FMI 3.0 only, each refusing the other
    version by name; fmu_subsystem picks the right class for either."""
    fmi2, fmi3 = fmus
    with pytest.raises(FmuRefusedError, match=re.escape("FMI version 3.0 is not supported here "
                                                        "(FMI 2.0 co-simulation only)")):
        FmuSubsystem(fmi3, "wrong")
    with pytest.raises(FmuRefusedError, match=re.escape("FMI version 2.0 is not supported here "
                                                        "(FMI 3.0 co-simulation only)")):
        Fmu3Subsystem(fmi2, "wrong")
    assert type(fmu_subsystem(fmi2, "a")) is FmuSubsystem
    assert type(fmu_subsystem(fmi3, "b")) is Fmu3Subsystem


@pytest.mark.parametrize(("status", "name"), [(2, "fmi3Discard"), (3, "fmi3Error")])
def test_fmi3_failure_mid_run_is_named_like_the_fmi2_case(tmp_path, fmus, capsys, status,
                                                          name):
    """As the FMI 2.0 fault test: the step from t = 0.3 s fails; exit status 2, the message
    names the instance, fmi3DoStep, the time and the status; the HDF5 file opens, says
    'failed' and holds the completed times 0, 0.1, 0.2, 0.3 s."""
    out = tmp_path / "partial.h5"
    code = main(["simulate", str(failing_pair_file(tmp_path, fmus[1], status)), "--stop", "1",
                 "--step", "0.1", "--implicit", "--acceleration", "iqn-ils", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert f"right: fmi3DoStep failed at t = 0.3 s: returned {name}" in err
    results = read_results(out)
    assert results["status"] == "failed"
    assert f"returned {name}" in results["error"]
    assert np.allclose(results["time"], [0.0, 0.1, 0.2, 0.3])
    with h5py.File(out) as f:
        assert f["diagnostics/iterations"].shape == (3,)


def test_fmi3_discard_is_distinguishable_from_error_and_termination(fmus):
    """fmi3Discard raises a StepDiscardedError (retry possible), fmi3Error only the call error,
    terminateSimulation a TerminationRequestedError; all name instance, call and time t = 0.1."""
    cases = ((2, {"fail_time": 0.15, "fail_status": 2}, Fmi3StepDiscardedError),
             (3, {"fail_time": 0.15, "fail_status": 3}, Fmi3CallError),
             (None, {"terminate_time": 0.15}, TerminationRequestedError))
    for status, start, kind in cases:
        subs = [Fmu3Subsystem(fmus[1], "left"), Fmu3Subsystem(fmus[1], "right")]
        system = CoupledSystem(subs, OSCILLATOR_CONNECTIONS, {"right": start})
        with pytest.raises(kind) as info:
            Execution(system, make_scheme("jacobi")).run(1.0, 0.1)
        assert type(info.value) is kind
        assert isinstance(info.value, StepDiscardedError) == (status == 2)
        assert (info.value.instance, info.value.call) == ("right", "fmi3DoStep")
        assert info.value.time == pytest.approx(0.1)
        if status is None:
            assert "lastSuccessfulTime = 0.1 s" in str(info.value)
        else:
            assert info.value.status == status
            assert "injected failure" in str(info.value)
