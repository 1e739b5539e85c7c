"""The project's FMUs through the generic master (``cosim.master``): the C vehicle on the
paper bridge, coupled implicitly, equals the test suite's own Gauss–Seidel loop."""

from __future__ import annotations

import numpy as np
from fmu_support import TrainCoupling, bridge_fmu, vehicle_c_fmu

from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.interface import InterfaceMapping, check_fmu
from cosim.interface.connected_fmu import InterfaceFMU
from cosim.interface.mapped_connections import map_connections
from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmuSubsystem
from cosim.master.observers import MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.system import ConnectionSpec

H, STEPS = 0.01, 30
# Front end 20 m onto track 1 (2.25 m left of the axis of the R = 750 m deck).
VEHICLE = {"s_front0": 20.0, "bridge_length": 207.0 * (1 - 2.25 / 750.0)}


def _connections() -> list[ConnectionSpec]:
    """docs/interface.md §4 for one vehicle on slots 1..8."""
    out = []
    for k in range(1, 9):
        for q in ("s", "v", "y", "Fx", "Fy", "Fz", "track", "on_bridge"):
            target = "active" if q == "on_bridge" else q
            out.append(ConnectionSpec("veh", f"wheel[{k}].{q}", "bridge", f"contact[{k}].{target}"))
        for q in ("uy", "uz", "vy", "vz", "ay", "az"):
            out.append(ConnectionSpec("bridge", f"contact[{k}].{q}", "veh", f"wheel[{k}].{q}"))
    return out


MEASURES = [ConvergenceMeasure("absolute", 1e-8, "bridge.*", 1e5),
            ConvergenceMeasure("absolute", 1e-8, "veh.*", 1e-3)]


def _run_master(vehicle_fmu_path, connections) -> np.ndarray:
    system = CoupledSystem(
        [FmuSubsystem(vehicle_fmu_path, "veh"), FmuSubsystem(bridge_fmu(8), "bridge")],
        connections, {"veh": VEHICLE, "bridge": {}})
    recorder = MemoryRecorder()
    scheme = make_scheme("gauss-seidel", True, acceleration=make_acceleration("aitken"),
                         max_iterations=50, measures=MEASURES)
    Execution(system, scheme, [recorder]).run(STEPS * H, H)
    return recorder.values("bridge.deck_mid.uz")[1:]


def test_master_reproduces_the_reference_coupling_loop():
    """Implicit Gauss–Seidel with Aitken relaxation, converged to 1e-8 of 100 kN on the
    bridge's inputs and of 1 mm on the vehicle's: the deck-midpoint history equals that of
    the test loop iterated to 1e-12 within 1e-10 m (the converged discrete solution is the
    same; the tolerance of 1e-3 N times the deck compliance of ~1e-9 m/N bounds the gap),
    on a signal of about 1e-4 m."""
    master = _run_master(vehicle_c_fmu(), _connections())

    bridge = InterfaceFMU(bridge_fmu(8), "bridge", "reference_bridge")
    vehicle = InterfaceFMU(vehicle_c_fmu(), "vehicle", "reference_vehicle", parameters=VEHICLE)
    loop = TrainCoupling([vehicle], bridge, rel_tol=1e-12, max_iterations=50)
    reference = np.empty(STEPS)
    try:
        for n in range(STEPS):
            loop.step(n * H, H)
            reference[n] = bridge.get(["deck_mid.uz"])["deck_mid.uz"]
    finally:
        bridge.close()
        vehicle.close()
    assert len(master) == STEPS
    assert np.max(np.abs(reference)) > 5e-5
    np.testing.assert_allclose(master, reference, rtol=0, atol=1e-10)


VENDOR_MAPPING = {"variables": {
    **{f"wheel[{{k}}].{q}": f"W{{k}}_{q}" for q in (
        "s", "v", "y", "track", "on_bridge", "uy", "uz", "vy", "vz", "ay", "az")},
    **{f"wheel[{{k}}].F{c}": {"name": f"W{{k}}_F{c}", "unit": "kN", "scale": 1000.0}
       for c in "xyz"},
}}


def _vendor_name(name: str) -> str:
    """``wheel[3].Fz`` -> ``W3_Fz``; ground inputs and parameters keep their names."""
    if name.startswith("ground.") or "[" not in name:
        return name
    k = name[name.index("[") + 1:name.index("]")]
    return f"W{k}_{name.split('.')[1]}"


def test_master_connects_a_renamed_rescaled_vehicle_through_the_mapping(tmp_path):
    """The C vehicle renamed (``W3_Fz``) and reporting forces in kN conforms through the
    mapping, and the interface's connection table rewritten by map_connections (names, and
    the kN -> N factor folded into the connection scale) gives the master run of the
    canonical FMU: deck history within the convergence bound (1e-10 m); the forces agree
    to rounding of the kN scaling."""
    vendor = build_c_vehicle(tmp_path / "vendor.fmu", names=_vendor_name, force_unit="kN")
    mapping = InterfaceMapping.from_dict(VENDOR_MAPPING)
    check_fmu(vendor, "vehicle", mapping)
    connections = map_connections(_connections(), {"veh": mapping})
    fz = next(c for c in connections if c.target_variable == "contact[3].Fz")
    assert (fz.source_variable, fz.scale, fz.offset) == ("W3_Fz", 1000.0, 0.0)
    mapped = _run_master(vendor, connections)
    canonical = _run_master(vehicle_c_fmu(), _connections())
    assert np.max(np.abs(canonical)) > 5e-5
    np.testing.assert_allclose(mapped, canonical, rtol=0, atol=1e-10)
