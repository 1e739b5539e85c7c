"""The FMU subsystem's hot path (set, step and get without ctypes argument conversion; the
state calls without their checks on fmi2OK) against FMPy's typed calls, bit for bit.

Both instances are the C mass–spring test FMU with the same parameters, driven with the same
inputs of all three types; an FMU is deterministic, so any difference in what the calls pass
or return (a value reference, a count, a truncated pointer, the status) shows as unequal
outputs or as an error. Tolerance: none (the same C code on the same arguments).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from fmpy import extract
from fmpy.fmi2 import FMU2Slave

from cosim.master.coupling import CoupledSystem
from cosim.master.fmu import FmiCallError, FmuSubsystem
from cosim.master.system import ConnectionSpec
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.variables import VariableType

REAL, INTEGER, BOOLEAN = VariableType.REAL, VariableType.INTEGER, VariableType.BOOLEAN
PARAMETERS = {"k_wall": 3.0, "k_couple": 2.0, "c_wall": 0.1, "x0": 0.4, "n_substeps": 7}


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def _coupled(fmu, all_types: bool):
    """``b`` takes its inputs from ``a``: with ``all_types`` u, f_in (Real), tag_in (Integer),
    flag_in (Boolean) and every output is kept (three get calls, three set calls); else u,
    f_in and the Real outputs x, v (one of each: the closure for a single transfer each
    way). ``b`` is the instance under test, its input buffers are written directly."""
    a, b = FmuSubsystem(fmu, "a"), FmuSubsystem(fmu, "b")
    connections = [ConnectionSpec("a", "x", "b", "u"), ConnectionSpec("a", "f_out", "b", "f_in")]
    if all_types:
        connections += [ConnectionSpec("a", "counter", "b", "tag_in"),
                        ConnectionSpec("a", "x_positive", "b", "flag_in")]
    system = CoupledSystem([a, b], connections, {"b": PARAMETERS},
                           record=None if all_types else ["b.x", "b.v"])
    b.setup(0.0, None, system.start_values["b"])
    b.initialize()
    b.expect_rollback(True)
    return system, b


def _reference(fmu, sub: FmuSubsystem) -> FMU2Slave:
    md = sub.model_description
    ref = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="reference")
    ref.instantiate()
    ref.setupExperiment(startTime=0.0)
    for name, value in PARAMETERS.items():
        vr = [sub.variables[name].value_reference]
        if isinstance(value, int):
            ref.setInteger(vr, [value])
        else:
            ref.setReal(vr, [value])
    ref.enterInitializationMode()
    ref.exitInitializationMode()
    return ref


def _vrs(sub, names):
    return [sub.variables[n].value_reference for n in names]


@pytest.mark.parametrize("all_types", [True, False])
def test_advance_passes_and_returns_what_the_typed_calls_do(fmu, all_types):
    """Ten steps with new inputs of every type each step, through ``advance`` and through
    FMPy's setReal/setInteger/setBoolean, doStep, getReal/getInteger/getBoolean: every output
    bitwise equal; a rollback (save, step, restore, step) reproduces the step exactly."""
    _, sub = _coupled(fmu, all_types)
    ref = _reference(fmu, sub)
    rng = np.random.default_rng(11)
    t, h = 0.0, 0.05
    inputs, outputs = sub.inputs, sub.outputs
    for _ in range(10):
        inputs.values[REAL][:] = rng.standard_normal(len(inputs.values[REAL]))
        inputs.values[INTEGER][:] = rng.integers(-50, 50, len(inputs.values[INTEGER]))
        inputs.values[BOOLEAN][:] = rng.integers(0, 2, len(inputs.values[BOOLEAN]))
        index = sub.save_state()
        sub.advance(t, h)
        first = {k: outputs.values[k].copy() for k in (REAL, INTEGER, BOOLEAN)}
        sub.restore_state(index)
        sub.advance(t, h)
        sub.release_state(index)
        ref.setReal(_vrs(sub, inputs.names[REAL]), list(inputs.values[REAL]))
        if all_types:
            ref.setInteger(_vrs(sub, inputs.names[INTEGER]), list(inputs.values[INTEGER]))
            ref.setBoolean(_vrs(sub, inputs.names[BOOLEAN]), list(inputs.values[BOOLEAN]))
        ref.doStep(t, h)
        flags = ref.getBoolean(_vrs(sub, outputs.names[BOOLEAN]))
        expected = {REAL: ref.getReal(_vrs(sub, outputs.names[REAL])),
                    INTEGER: ref.getInteger(_vrs(sub, outputs.names[INTEGER])),
                    BOOLEAN: [int(v) for v in flags]}
        for k, values in expected.items():
            np.testing.assert_array_equal(outputs.values[k], first[k])
            if k is REAL:
                np.testing.assert_array_equal(outputs.values[k].view(np.uint64),
                                              np.array(values).view(np.uint64))
            else:
                assert outputs.values[k].tolist() == values
        t += h
    assert len(sub._real_set) + len(sub._discrete_set) == len(sub._get_active) == (
        3 if all_types else 1)
    if all_types:  # the counter counts steps and is part of the state: restored steps count once
        assert outputs.values[INTEGER][outputs.names[INTEGER].index("counter")] == 10
    sub.terminate()
    ref.terminate()
    ref.freeInstance()
    shutil.rmtree(ref.unzipDirectory, ignore_errors=True)


def test_a_failed_step_still_raises_and_refuses_the_state_calls(fmu):
    """fmi2Error from the step (``fail_time``) raises FmiCallError naming fmi2DoStep; then
    save and restore are refused without an FMI call (FMI 2.0 §2.1.3) and release drops the
    state unfreed: fmi2FreeFMUstate is not called (the C test FMU would accept it)."""
    a, b = FmuSubsystem(fmu, "a"), FmuSubsystem(fmu, "b")
    system = CoupledSystem([a, b], [ConnectionSpec("a", "x", "b", "u")],
                           {"b": {"fail_time": 0.1, "fail_status": 3}})
    b.setup(0.0, None, system.start_values["b"])
    b.initialize()
    b.expect_rollback(True)
    index = b.save_state()
    b.advance(0.0, 0.1)
    with pytest.raises(FmiCallError, match="fmi2DoStep"):
        b.advance(0.1, 0.1)
    for call in (b.save_state, lambda: b.restore_state(index)):
        with pytest.raises(Exception, match="not called"):
            call()
    requested = []
    function = b._function

    def recorded(name):
        requested.append(name)
        return function(name)

    b._function = recorded
    b.release_state(index)
    assert not b._states
    assert "fmi2FreeFMUstate" not in requested
    b._function = function
    b.terminate()
