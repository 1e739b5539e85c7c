"""The FMU subsystem through FMPy on the C mass–spring test FMU: values, types, state, errors."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmuSubsystem
from cosim.master.observers import MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.system import ConnectionSpec
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.variables import VariableType


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def test_free_oscillation_matches_the_closed_form(fmu):
    """x'' = −4x from x0 = 1: x = cos(2t); 50 RK4 sub-steps of 0.002 s: error < 1e-9."""
    sub = FmuSubsystem(fmu, "single")
    system = CoupledSystem([sub], [], {"single": {"k_wall": 4.0, "x0": 1.0, "n_substeps": 50}})
    recorder = MemoryRecorder()
    Execution(system, make_scheme("jacobi"), [recorder]).run(1.0, 0.1)
    assert np.max(np.abs(recorder.values("single.x") - np.cos(2 * recorder.time))) < 1e-9


def test_integer_and_boolean_connections_move_values(fmu):
    """Integer and Boolean values travel one connection per macro step (explicit Jacobi, inputs
    from the outputs at the step start). a.tag_out echoes a's start value 7 from t = 0, so b has
    it after step 1. a.x = cos(t) > 0 at t = 0, 1; a.flag_in ← a.x_positive and
    b.flag_in ← a.flag_out make b.flag_out the sign of a.x two steps earlier."""
    a, b = FmuSubsystem(fmu, "a"), FmuSubsystem(fmu, "b")
    connections = [ConnectionSpec("a", "tag_out", "b", "tag_in"),
                   ConnectionSpec("a", "flag_out", "b", "flag_in"),
                   ConnectionSpec("a", "x_positive", "a", "flag_in")]
    system = CoupledSystem([a, b], connections,
                           {"a": {"tag_in": 7, "x0": 1.0, "k_wall": 1.0}})
    recorder = MemoryRecorder()
    Execution(system, make_scheme("jacobi"), [recorder]).run(3.0, 1.0)
    assert list(recorder.values("b.tag_out")) == [0, 7, 7, 7]
    assert list(recorder.values("a.counter")) == [0, 1, 2, 3]
    # a.x = cos(t) is positive at t = 0 and 1, negative at 2 and 3
    assert list(recorder.values("a.x_positive")) == [1, 1, 0, 0]
    assert list(recorder.values("b.flag_out")) == [0, 0, 1, 1]


def test_rollback_restores_the_full_state(fmu):
    """Save, step, restore, step again: the same outputs of every type to the last bit (the
    Integer step counter too, which only a restored state brings back to where it was)."""
    sub = FmuSubsystem(fmu, "s")
    system = CoupledSystem([sub], [], {"s": {"x0": 1.0}})
    sub.setup(0.0, None, system.start_values["s"])
    sub.initialize()
    index = sub.save_state()
    sub.advance(0.0, 0.5)
    first = {t: values.copy() for t, values in system.outputs.items()}
    assert first[VariableType.INTEGER].size and first[VariableType.INTEGER].any()
    sub.restore_state(index)
    sub.advance(0.0, 0.5)
    for t, values in system.outputs.items():
        assert np.array_equal(values, first[t]), t
    sub.release_state(index)
    sub.terminate()


def test_directional_derivative_equals_finite_difference(fmu):
    """The FMU's step sensitivity d(x, v, f_out)/d(u, f_in) equals a central difference of two
    rolled-back steps (the step is affine, so both agree to round-off, 1e-8 relative)."""
    sub = FmuSubsystem(fmu, "s")
    other = FmuSubsystem(fmu, "o")
    system = CoupledSystem([sub, other], [ConnectionSpec("o", "x", "s", "u"),
                                          ConnectionSpec("o", "f_out", "s", "f_in")],
                           {"s": {"k_couple": 3.0, "x0": 0.2, "method": 1}})
    sub.setup(0.0, None, system.start_values["s"])
    sub.initialize()
    u = system.inputs[next(iter(system.inputs))]
    y = system.outputs[next(iter(system.outputs))][:3]
    index = sub.save_state()
    u[:] = [0.1, 0.5]
    sub.advance(0.0, 0.1)
    jac = sub.output_input_jacobian()
    fd = np.zeros_like(jac)
    for j in range(2):
        columns = []
        for sign in (1.0, -1.0):
            sub.restore_state(index)
            u[:] = [0.1, 0.5]
            u[j] += sign * 1e-4
            sub.advance(0.0, 0.1)
            columns.append(y.copy())
        fd[:, j] = (columns[0] - columns[1]) / 2e-4
    assert np.allclose(jac, fd, rtol=1e-8, atol=1e-10)
    sub.release_state(index)
    sub.terminate()
