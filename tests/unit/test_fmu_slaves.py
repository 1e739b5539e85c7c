"""The slave classes built directly (no FMI): slot count, state save/restore semantics."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from bridge_fmu.cosim_bridge_slave import CosimBridge, slot_count
from vehicle_fmu.cosim_vehicle_slave import CosimVehicle


def test_slot_count_is_read_from_the_instance_resources(tmp_path):
    """Each instance reads n_contacts from its own resources folder; 80 without the file."""
    (tmp_path / "cosim_bridge_structure.toml").write_text("n_contacts = 3\n")
    assert slot_count(str(tmp_path)) == 3
    assert slot_count(None) == 80
    slave = CosimBridge(instance_name="b", resources=str(tmp_path))
    names = {v.name for v in slave.vars.values()}
    assert "contact[3].Fz" in names and "contact[4].Fz" not in names


def _vehicle() -> CosimVehicle:
    slave = CosimVehicle(instance_name="v")
    slave.radius, slave.cant, slave.s_front0 = 0.0, 0.0, 30.0
    slave.exit_initialization_mode()
    return slave


def _step(slave: CosimVehicle, n: int, h: float = 5e-3) -> np.ndarray:
    slave._rail[:, 1] = -1e-3 * np.sin(0.5 * n)  # uz under every wheel
    slave._rail[:, 5] = 2.5e-4 * np.sin(0.5 * n) / h**2
    slave.do_step(n * h, h)
    return np.concatenate([slave._out.ravel(), slave._monitor])


def test_state_is_copied_on_save_and_on_restore():
    """A state restored, stepped and restored again reproduces the first continuation bit
    for bit (restore copies, so stepping cannot alter the saved state), and the buffers the
    FMI getters read are the ones restored (updated in place)."""
    slave = _vehicle()
    for n in range(3):
        _step(slave, n)
    state = slave._get_fmu_state()
    out_buffer = slave._out
    first = _step(slave, 3)
    slave._set_fmu_state(state)
    assert slave._out is out_buffer
    again = _step(slave, 3)
    slave._set_fmu_state(state)
    np.testing.assert_array_equal(_step(slave, 3), first)
    np.testing.assert_array_equal(again, first)


def test_state_serialises_to_bytes_with_pickle():
    """The serialised state is binary (pickle) and restores the same continuation."""
    slave = _vehicle()
    _step(slave, 0)
    blob = CosimVehicle._fmu_state_to_bytes(slave._get_fmu_state())
    assert isinstance(blob, bytes) and blob[:1] == pickle.PROTO
    first = _step(slave, 1)
    slave._set_fmu_state(CosimVehicle._fmu_state_from_bytes(blob))
    np.testing.assert_array_equal(_step(slave, 1), first)


def test_outputs_are_not_settable():
    """Outputs have no setter (pythonfmu then refuses fmi2SetReal on them)."""
    slave = CosimVehicle(instance_name="v")
    fz = next(v for v in slave.vars.values() if v.name == "wheel[1].Fz")
    uz = next(v for v in slave.vars.values() if v.name == "wheel[1].uz")
    assert fz.setter is None and uz.setter is not None
    uz.setter(0.25)
    assert slave._rail[0, 1] == pytest.approx(0.25)
