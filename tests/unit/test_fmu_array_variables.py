"""Bulk Real access of the slaves against pythonfmu's one-variable-at-a-time path."""

from __future__ import annotations

import numpy as np
import pytest
from pythonfmu import Fmi2Slave

from bridge_fmu.cosim_bridge_slave import CosimBridge
from vehicle_fmu.cosim_vehicle_slave import CosimVehicle


def _reals(slave: Fmi2Slave, causality: str) -> list[int]:
    return [v.value_reference for v in slave.vars.values()
            if type(v).__name__ == "Real" and v.causality.name == causality]


@pytest.fixture(params=["vehicle", "bridge"])
def slave(request) -> Fmi2Slave:
    if request.param == "vehicle":
        return CosimVehicle(instance_name="v")
    return CosimBridge(instance_name="b", n_contacts=6)


def test_bulk_set_and_get_match_the_per_variable_path(slave):
    """Inputs written in bulk (shuffled order) read back identically through pythonfmu's own
    getters, and bulk reads of inputs and outputs equal the per-variable reads: exact, since
    both copy the same float64 values."""
    rng = np.random.default_rng(3)
    inputs = list(rng.permutation(_reals(slave, "input")))
    values = list(rng.normal(size=len(inputs)))
    slave.set_real(inputs, values)
    assert Fmi2Slave.get_real(slave, inputs) == values
    outputs = _reals(slave, "output")
    for name in ("_out", "_rail", "_monitor"):
        buffer = getattr(slave, name, None)
        if buffer is not None:
            buffer[...] = rng.normal(size=buffer.shape)
    mixed = list(rng.permutation(inputs + outputs))
    assert slave.get_real(mixed) == Fmi2Slave.get_real(slave, mixed)


def test_requests_outside_the_arrays_take_the_generic_path(slave):
    """A request including a parameter (not an array element) is served by pythonfmu's path,
    with the same values; writing an output is refused: logged at error level, nothing
    set (pythonfmu's own path raises, which its wrapper turns into fmi2Fatal)."""
    parameter = next(v.value_reference for v in slave.vars.values()
                     if type(v).__name__ == "Real" and v.causality.name == "parameter")
    some = [parameter, *_reals(slave, "input")[:3]]
    assert slave.get_real(some) == Fmi2Slave.get_real(slave, some)
    output = _reals(slave, "output")[:1]
    before = slave.get_real(output)
    slave.set_real(output, [1.0])
    assert slave.get_real(output) == before
    assert "is an output and cannot be set" in slave.log_queue[-1].msg
    with pytest.raises(TypeError):
        Fmi2Slave.set_real(slave, output, [1.0])


def _of_type(slave: Fmi2Slave, kind: str, causality: str) -> list[int]:
    return [v.value_reference for v in slave.vars.values()
            if type(v).__name__ == kind and v.causality.name == causality]


def test_bulk_integer_and_boolean_inputs_match_the_per_variable_path():
    """The bridge's discrete inputs (contact[i].track, contact[i].active) written in bulk,
    in shuffled order, read back identically through pythonfmu's own getters, and bulk reads
    equal per-variable reads, with Python int and bool values."""
    slave = CosimBridge(instance_name="b", n_contacts=6)
    rng = np.random.default_rng(5)
    for kind, draw in (("Integer", lambda n: [int(v) for v in rng.integers(1, 3, n)]),
                       ("Boolean", lambda n: [bool(v) for v in rng.integers(0, 2, n)])):
        vrs = list(rng.permutation(_of_type(slave, kind, "input")))
        assert len(vrs) == 6
        values = draw(len(vrs))
        setter, getter = (f"set_{kind.lower()}", f"get_{kind.lower()}")
        getattr(slave, setter)(vrs, values)
        assert getattr(Fmi2Slave, getter)(slave, vrs) == values
        bulk = getattr(slave, getter)(vrs)
        assert bulk == values
        assert all(type(v) is type(values[0]) for v in bulk)


def test_bulk_integer_and_boolean_outputs_of_the_vehicle_match_the_per_variable_path():
    """The vehicle's discrete outputs (wheel[k].track, wheel[k].on_bridge) read in bulk equal
    pythonfmu's per-variable reads after the buffers change."""
    slave = CosimVehicle(instance_name="v")
    rng = np.random.default_rng(9)
    slave._track_out[:] = rng.integers(1, 3, slave._track_out.shape)
    slave._on_bridge[:] = rng.integers(0, 2, slave._on_bridge.shape).astype(bool)
    for kind in ("Integer", "Boolean"):
        vrs = list(rng.permutation(_of_type(slave, kind, "output")))
        assert len(vrs) == 8
        getter = f"get_{kind.lower()}"
        assert getattr(slave, getter)(vrs) == getattr(Fmi2Slave, getter)(slave, vrs)
