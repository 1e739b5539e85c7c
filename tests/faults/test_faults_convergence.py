"""Coupling that does not converge follows the configured policy: raise, warn or accept.

The stiff split (a 1 kg mass pressed by a 1e4 N/m penalty spring against a 100 kg one,
backward-Euler C FMUs, H = 0.1 s, so H·sqrt(k/m) = 10) diverges under plain Jacobi
iteration: the light mass's step gives dx1/dF = H²/(m1 + H²k1) = 0.0099 m/N, the penalty
side dF/du = k_p·(H²k_p/(m2 + H²(k2 + k_p)) − 1) = −5025 N/m, so the Jacobi iteration matrix
[[0, a], [b, 0]] has eigenvalues ±sqrt(ab) of modulus 7.05: three iterations cannot meet a
relative tolerance of 1e-10 at any step. The policy decides what happens, and every step's
outcome is recorded in the diagnostics and in the HDF5 file.
"""

from __future__ import annotations

import logging

import h5py
import numpy as np
import pytest

from cosim.errors import ConvergenceError
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.execution import Execution
from cosim.master.hdf5_recorder import HDF5Recorder, read_results
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.systems import stiff_split_fmus

K_PENALTY = 1e4
H = 0.1
STOP = 0.5
TOL = 1e-10
MAX_IT = 3


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def scheme(policy: str, min_iterations: int = 1, tol: float = TOL):
    return make_scheme("jacobi", implicit=True, policy=policy, min_iterations=min_iterations,
                       max_iterations=MAX_IT,
                       default_measure=ConvergenceMeasure("relative", tol))


def test_policy_raise_stops_with_step_time_iterations_and_residual(fmu, tmp_path):
    """The first step does not converge: ConvergenceError names step 1, t = 0.1 s, 3
    iterations and a residual above the tolerance; the file says 'failed', holds the start
    time only, and its error is the same message."""
    out = tmp_path / "raise.h5"
    with pytest.raises(ConvergenceError) as info:
        Execution(stiff_split_fmus(fmu, K_PENALTY), scheme("raise"),
                  [HDF5Recorder(out)]).run(STOP, H)
    err = info.value
    assert (err.step, err.iterations) == (1, MAX_IT)
    assert err.time == pytest.approx(H)
    assert err.residual > TOL
    assert "did not converge at step 1 (t = 0.1 s) after 3 iterations" in str(err)
    results = read_results(out)
    assert results["status"] == "failed" and results["error"] == str(err)
    assert np.array_equal(results["time"], [0.0])


@pytest.mark.parametrize("policy", ["warn", "accept"])
def test_policies_warn_and_accept_go_on_and_record_every_step(fmu, tmp_path, caplog, policy):
    """Every step ends unconverged after 3 iterations: 'warn' logs one warning per step,
    'accept' none; the outcome, the iterations, the converged flag and the residual of each
    step are in the diagnostics and in the file, identical; the file says 'completed'."""
    out = tmp_path / f"{policy}.h5"
    diagnostics = DiagnosticsRecorder()
    with caplog.at_level(logging.WARNING, logger="cosim.master"):
        Execution(stiff_split_fmus(fmu, K_PENALTY), scheme(policy),
                  [HDF5Recorder(out), diagnostics]).run(STOP, H)
    n = round(STOP / H)
    outcome = "warned" if policy == "warn" else "accepted"
    assert diagnostics.outcomes == [outcome] * n
    warnings = caplog.text.count("coupling did not converge")
    assert warnings == (n if policy == "warn" else 0)
    with h5py.File(out) as f:
        assert f.attrs["status"] == "completed"
        assert [o.decode() for o in f["diagnostics/outcome"][:]] == [outcome] * n
        assert np.array_equal(f["diagnostics/converged"][:], np.zeros(n))
        assert np.array_equal(f["diagnostics/iterations"][:], np.full(n, MAX_IT))
        residual = f["diagnostics/residual"][:]
    assert np.all(residual > TOL)
    assert np.array_equal(residual, [max(d.residuals) for d in diagnostics.steps])


def test_accepted_steps_continue_from_the_last_iterate(fmu):
    """'accept' goes on with the third iterate of every step: the same trajectory as a run
    that is forced to take exactly three iterations (min_iterations = 3) and then counts
    them as converged (a tolerance of 1e300), bit for bit."""
    histories = []
    for sch in (scheme("accept"), scheme("raise", min_iterations=MAX_IT, tol=1e300)):
        memory = MemoryRecorder()
        Execution(stiff_split_fmus(fmu, K_PENALTY), sch, [memory]).run(STOP, H)
        histories.append(memory.table())
    assert np.array_equal(histories[0], histories[1])
