"""FMU state of the slaves whose buffers are one block: a save is one copy of the block, a
restore copies it back. Checked through every FMI variable of the interface, read by
pythonfmu's own per-variable getters, so nothing depends on how the buffers are laid out.

Every comparison is exact: a restored FMU must behave bitwise as when the state was taken
(``docs/interface.md`` §5), and the same inputs give the same floating-point operations.
"""

from __future__ import annotations

import numpy as np
from pythonfmu import Fmi2Slave

from bridge_fmu.cosim_bridge_slave import CosimBridge
from vehicle_fmu.cosim_vehicle_slave import CosimVehicle

H = 5e-3
_TYPES = ("Real", "Integer", "Boolean")


def _refs(slave: Fmi2Slave, kind: str, causality: str) -> list[int]:
    return [v.value_reference for v in slave.vars.values()
            if type(v).__name__ == kind and v.causality.name == causality]


def _all_values(slave: Fmi2Slave) -> dict[str, list]:
    """Every input and output of the slave, by pythonfmu's per-variable getters."""
    return {f"{kind} {causality}": getattr(Fmi2Slave, f"get_{kind.lower()}")(
        slave, _refs(slave, kind, causality))
        for kind in _TYPES for causality in ("input", "output")}


def _vehicle() -> CosimVehicle:
    slave = CosimVehicle(instance_name="v")
    slave.s_front0 = 2.0  # the first wheelset comes onto the bridge during the first steps
    slave.exit_initialization_mode()
    return slave


def _drive_vehicle(slave: CosimVehicle, n: int, rng: np.random.Generator) -> None:
    inputs = _refs(slave, "Real", "input")
    slave.set_real(inputs, [float(x) for x in 1e-4 * rng.normal(size=len(inputs))])
    assert slave.do_step(n * H, H)


def _bridge() -> CosimBridge:
    slave = CosimBridge(instance_name="b", n_contacts=8)
    slave.exit_initialization_mode()
    return slave


def _drive_bridge(slave: CosimBridge, n: int, rng: np.random.Generator) -> None:
    by_name = {v.name: v.value_reference for v in slave.vars.values()}
    slots = range(1, 9)
    slave.set_boolean([by_name[f"contact[{i}].active"] for i in slots],
                      [bool(i != 3 + n % 2) for i in slots])
    slave.set_integer([by_name[f"contact[{i}].track"] for i in slots], [1] * 8)
    values = []
    for i in slots:
        values += [20.0 * i + 30.0 * n * H, 30.0, 0.75 * (-1) ** i,
                   0.0, 2e3 * rng.normal(), -7e4 * (1 + 0.1 * rng.normal())]
    names = [f"contact[{i}].{q}" for i in slots for q in ("s", "v", "y", "Fx", "Fy", "Fz")]
    slave.set_real([by_name[name] for name in names], values)
    slave.set_real([by_name[f"ground.{q}"] for q in ("a_east", "a_north", "a_up")],
                   [float(x) for x in rng.normal(size=3)])
    assert slave.do_step(n * H, H)


def _round_trip(slave: Fmi2Slave, drive) -> None:
    rng = np.random.default_rng(21)
    for n in range(3):
        drive(slave, n, rng)
    saved = slave._get_fmu_state()
    at_save = _all_values(slave)
    blob = type(slave)._fmu_state_to_bytes(saved)
    continuations = []
    for restore in (saved, saved, type(slave)._fmu_state_from_bytes(blob)):
        for n in range(3, 6):
            drive(slave, n, np.random.default_rng(n))
        continuations.append(_all_values(slave))
        slave._set_fmu_state(restore)
        assert _all_values(slave) == at_save
    assert continuations[0] == continuations[1] == continuations[2]
    assert continuations[0]["Real output"] != at_save["Real output"]


def test_vehicle_state_round_trip_restores_every_variable_any_number_of_times():
    """A vehicle state saved with the wheels entering the bridge: after three further steps
    with other inputs each restore (twice from the state, once from its pickled bytes) gives
    back every input and output, and the continuations from it are the same."""
    _round_trip(_vehicle(), _drive_vehicle)


def test_bridge_state_round_trip_restores_every_variable_any_number_of_times():
    """The same for the bridge, with an inactive slot that changes between the steps (the
    Integer and Boolean inputs are in the state too)."""
    _round_trip(_bridge(), _drive_bridge)


def test_saved_state_is_unaffected_by_later_steps_and_restores():
    """The saved buffers are a copy: stepping and restoring leave them as they were, and
    the physical state object is the one saved (the models never change it in place)."""
    for slave, drive in ((_vehicle(), _drive_vehicle), (_bridge(), _drive_bridge)):
        rng = np.random.default_rng(22)
        drive(slave, 0, rng)
        saved = slave._get_fmu_state()
        copy = {k: (np.copy(v) if isinstance(v, np.ndarray) else v) for k, v in saved.items()}
        for _ in range(3):  # each from the restored state's time, t = H (other inputs)
            drive(slave, 1, rng)
            slave._set_fmu_state(saved)
        for key, value in copy.items():
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(saved[key], value)
            else:
                assert saved[key] is value
