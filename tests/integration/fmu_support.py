"""Shared pieces of the FMU integration tests: FMUs built once per session, test bridges.

The FMUs are built into one temporary folder per test session (``built_fmus``), so the
integration tests do not depend on, or change, ``fmus/build``.
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.fmu_build.python_fmus import build_bridge_fmu, build_vehicle_fmu

_BUILD_ROOT = Path(tempfile.mkdtemp(prefix="cosim_fmu_tests_"))
atexit.register(shutil.rmtree, _BUILD_ROOT, ignore_errors=True)


@functools.cache
def bridge_fmu(n_contacts: int) -> Path:
    """The bridge FMU with ``n_contacts`` slots, built once per session."""
    return build_bridge_fmu(_BUILD_ROOT / f"bridge_{n_contacts}.fmu", n_contacts)


@functools.cache
def vehicle_fmu() -> Path:
    """The pythonfmu vehicle FMU, built once per session."""
    return build_vehicle_fmu(_BUILD_ROOT / "vehicle.fmu")


@functools.cache
def vehicle_c_fmu() -> Path:
    """The C vehicle FMU, built once per session."""
    return build_c_vehicle(_BUILD_ROOT / "vehicle_c.fmu")


VENDOR_PARAMETERS = {"speed": "V", "s_front0": "S0", "track": "TrackNo",
                     "bridge_length": "BridgeLength"}
"""The vendor's names of the parameters a study sets (``docs/interface.md`` §2.1)."""


def vendor_name(name: str) -> str:
    """A third party's naming: ``wheel[3].Fz`` -> ``Fz_2L``, ``ground.a_up`` -> ``AccUp``,
    ``s_front0`` -> ``S0`` (:data:`VENDOR_PARAMETERS`)."""
    if name in VENDOR_PARAMETERS:
        return VENDOR_PARAMETERS[name]
    if name.startswith("ground."):
        return {"a_east": "AccEast", "a_north": "AccNorth", "a_up": "AccUp"}[name[7:]]
    k = int(name[name.index("[") + 1:name.index("]")])
    quantity = name.split(".")[1]
    return f"{quantity}_{(k + 1) // 2}{'L' if k % 2 else 'R'}"


VENDOR_MAPPING = """
description = "vehicle_c with vendor names, forces in kN, positions along the track in mm"
[variables]
"speed" = "V"
"s_front0" = { name = "S0", unit = "mm", scale = 0.001 }
"track" = "TrackNo"
"bridge_length" = { name = "BridgeLength", unit = "mm", scale = 0.001 }
"ground.a_east" = "AccEast"
"ground.a_north" = "AccNorth"
"ground.a_up" = "AccUp"
"wheel[{k}].s" = "s_{w}{side}"
"wheel[{k}].v" = "v_{w}{side}"
"wheel[{k}].y" = "y_{w}{side}"
"wheel[{k}].track" = "track_{w}{side}"
"wheel[{k}].on_bridge" = "on_bridge_{w}{side}"
"wheel[{k}].Fx" = { name = "Fx_{w}{side}", unit = "kN", scale = 1000.0 }
"wheel[{k}].Fy" = { name = "Fy_{w}{side}", unit = "kN", scale = 1000.0 }
"wheel[{k}].Fz" = { name = "Fz_{w}{side}", unit = "kN", scale = 1000.0 }
"wheel[{k}].uy" = "uy_{w}{side}"
"wheel[{k}].uz" = "uz_{w}{side}"
"wheel[{k}].vy" = "vy_{w}{side}"
"wheel[{k}].vz" = "vz_{w}{side}"
"wheel[{k}].ay" = "ay_{w}{side}"
"wheel[{k}].az" = "az_{w}{side}"
"""


@functools.cache
def vendor_c_vehicle() -> tuple[Path, Path]:
    """The C vehicle with a third party's naming (:func:`vendor_name`), its forces in kN and
    its position parameters (``S0``, ``BridgeLength``) in mm, and the mapping file
    (:data:`VENDOR_MAPPING`) that connects it; built once per session."""
    fmu = build_c_vehicle(_BUILD_ROOT / "vendor.fmu", names=vendor_name, force_unit="kN",
                          length_unit="mm")
    mapping = _BUILD_ROOT / "vendor_mapping.toml"
    mapping.write_text(VENDOR_MAPPING, encoding="utf-8")
    return fmu, mapping


def simply_supported_toml(path: Path, length: float, youngs_modulus: float, second_moment: float,
                          mass_per_length: float, element_length: float) -> Path:
    """Write the parameter file of ``BridgeParameters.simply_supported`` (same arguments).

    A straight single-span beam with fork supports, one track on the axis, no traffic mass.
    """
    text = f"""
[geometry]
radius = inf
spans = [{length!r}]
azimuth0_deg = 0.0
cant = 0.0
[deck]
superimposed_mass = 0.0
superimposed_gyration_radius = 0.0
[deck.material]
youngs_modulus = {youngs_modulus!r}
poisson_ratio = 0.25
density = {mass_per_length!r}
[deck.section]
area = 1.0
i_y = {second_moment!r}
i_z = {second_moment!r}
torsion_constant = {2.0 * second_moment!r}
[tracks]
offsets = [0.0]
rail_height = 0.0
[[supports]]
boundary = 0
restraints = ["longitudinal", "vertical", "lateral", "torsion"]
[[supports]]
boundary = 1
restraints = ["vertical", "lateral", "torsion"]
[cracked_stiffness]
deck_torsion = 1.0
[mesh]
max_element_length = {element_length!r}
[traffic_mass]
tracks = []
"""
    path.write_text(text)
    return path


def _serve(connection, args: tuple, kwargs: dict) -> None:
    """Worker process: own one InterfaceFMU and run the calls received on ``connection``."""
    from cosim.interface.connected_fmu import InterfaceFMU

    fmu = InterfaceFMU(*args, **kwargs)
    states: dict[int, object] = {}
    while True:
        method, call_args = connection.recv()
        if method == "close":
            fmu.close()
            connection.send(None)
            return
        if method == "save_state":
            handle = len(states) + 1
            states[handle] = fmu.save_state()
            connection.send(handle)
        elif method in ("restore_state", "free_state"):
            getattr(fmu, method)(states[call_args[0]])
            if method == "free_state":
                del states[call_args[0]]
            connection.send(None)
        else:
            connection.send(getattr(fmu, method)(*call_args))


class ProcessFMU:
    """An :class:`~cosim.interface.connected_fmu.InterfaceFMU` running in its own process
    (spawned), with the same methods; values cross the pipe pickled, hence exactly."""

    def __init__(self, *args, **kwargs) -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, args, kwargs), daemon=True)
        self._process.start()

    def _call(self, method: str, *args):
        self._conn.send((method, args))
        return self._conn.recv()

    def __getattr__(self, method: str):
        if method.startswith("_"):
            raise AttributeError(method)
        return lambda *args: self._call(method, *args)

    def close(self) -> None:
        self._call("close")
        self._process.join(timeout=30)


_WHEEL_OUT = ("s", "v", "y", "Fx", "Fy", "Fz", "track", "on_bridge")
_RAIL = ("uy", "uz", "vy", "vz", "ay", "az")


class TrainCoupling:
    """Implicit co-simulation of vehicles and a bridge: Gauss–Seidel iterations with rollback.

    Wheel k of vehicle m (0-based) feeds bridge slot 8·m + k. Each iteration of a macro step
    restores the states saved at its start, steps every vehicle with the latest rail motion
    (end-of-step values), then the bridge with the vehicles' end-of-step positions and
    forces, until the wheel forces change by less than ``rel_tol`` of their largest
    magnitude. Works with in-process and per-process FMUs alike.
    """

    def __init__(self, vehicles, bridge, rel_tol: float = 1e-9, max_iterations: int = 20):
        self.vehicles, self.bridge = list(vehicles), bridge
        self.rel_tol, self.max_iterations = rel_tol, max_iterations
        self.rail: dict[str, float] = {}
        self.wheels: dict[str, float] = {}

    def _vehicle_inputs(self, m: int, ground: dict) -> dict:
        inputs = dict(ground)
        for k in range(1, 9):
            for q in _RAIL:
                inputs[f"wheel[{k}].{q}"] = self.rail.get(f"contact[{8 * m + k}].{q}", 0.0)
        return inputs

    def step(self, t: float, h: float, ground=(0.0, 0.0, 0.0)) -> int:
        """Advance from t to t + h; returns the iterations used."""
        import numpy as np

        fmus = [*self.vehicles, self.bridge]
        saved = [f.save_state() for f in fmus]
        ground_in = dict(zip(("ground.a_east", "ground.a_north", "ground.a_up"), ground,
                             strict=True))
        previous = None
        names = [f"contact[{8 * m + k}].{q}" for m in range(len(self.vehicles))
                 for k in range(1, 9) for q in _RAIL]
        for iteration in range(1, self.max_iterations + 1):
            if iteration > 1:
                for f, s in zip(fmus, saved, strict=True):
                    f.restore_state(s)
            bridge_in = dict(ground_in)
            for m, veh in enumerate(self.vehicles):
                veh.set(self._vehicle_inputs(m, ground_in))
                veh.do_step(t, h)
                out = veh.get([f"wheel[{k}].{q}" for k in range(1, 9) for q in _WHEEL_OUT])
                for k in range(1, 9):
                    for q in _WHEEL_OUT:
                        name = "active" if q == "on_bridge" else q
                        bridge_in[f"contact[{8 * m + k}].{name}"] = out[f"wheel[{k}].{q}"]
                        self.wheels[f"{m}.wheel[{k}].{q}"] = out[f"wheel[{k}].{q}"]
            self.bridge.set(bridge_in)
            self.bridge.do_step(t, h)
            self.rail = self.bridge.get(names)
            forces = np.array([bridge_in[f"contact[{i}].Fz"] for i in
                               range(1, 8 * len(self.vehicles) + 1)])
            if previous is not None and np.max(np.abs(forces - previous)) <= self.rel_tol * max(
                    1.0, float(np.max(np.abs(forces)))):
                break
            previous = forces
        for f, s in zip(fmus, saved, strict=True):
            f.free_state(s)
        return iteration
