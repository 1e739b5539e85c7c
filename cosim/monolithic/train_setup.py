"""One train–bridge setup built two ways: as a monolithic system and as a co-simulation.

:class:`TrainOnBridge` describes a short scenario (vehicles, track, bridge, ground motion).
:meth:`TrainOnBridge.monolithic` builds a :class:`~cosim.monolithic.system.MonolithicSystem`
from the physics classes; :meth:`TrainOnBridge.coupled_system` builds the master's
:class:`~cosim.master.coupling.CoupledSystem` of the bridge and vehicle slave classes (run
in-process, :mod:`cosim.monolithic.slave_process`) and a ground-motion source, connected as
``docs/interface.md`` §4 prescribes. The geometry follows the vehicle slave: each vehicle runs
on a circular (or straight) line of ``line_length`` whose bridge starts ``approach_length``
(reference arc length) after the line's origin, on the track at ``track_offset``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bridge_fmu.cosim_bridge_slave import CosimBridge
from bridge_fmu.damping import RayleighDamping
from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from cosim.master.coupling import CoupledSystem
from cosim.master.inprocess import InProcessSubsystem
from cosim.master.system import ConnectionSpec
from cosim.monolithic.slave_process import GROUND_OUTPUTS, GroundMotionSource, SlaveProcess
from cosim.monolithic.system import MonolithicSystem
from vehicle_fmu.cosim_vehicle_slave import CosimVehicle
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

__all__ = ["TrainOnBridge", "harmonic_ground_motion", "no_ground_motion", "train_connections"]

_FORWARD = ("s", "v", "y", "Fx", "Fy", "Fz", "track")
_RAIL = ("uy", "uz", "vy", "vz", "ay", "az", "vx", "yaw")
_PAPER_TOML = Path(str(resources.files("bridge_fmu") / "data" / "paper_bridge.toml"))


def no_ground_motion(t: float) -> NDArray:
    """Zero ground acceleration [m/s²] at every time."""
    del t
    return np.zeros(3)


def harmonic_ground_motion(t: float) -> NDArray:
    """A smooth three-component test excitation (east, north, up) [m/s²] at time t [s]:
    sines of amplitude 1.5, 1.0, 0.8 m/s² at 1.6, 2.3 and 5.8 Hz (about the Managua record's
    dominant frequencies, docs/ground-motion.md), starting at zero acceleration."""
    return np.array([1.5 * np.sin(2 * np.pi * 1.6 * t),
                     -1.0 * np.sin(2 * np.pi * 2.3 * t + 0.5),
                     0.8 * np.sin(2 * np.pi * 5.8 * t)])


def train_connections(n_vehicles: int) -> list[ConnectionSpec]:
    """The connection table of ``docs/interface.md`` §4: vehicle ``veh{m}`` (1-based) on
    bridge slots 8(m − 1) + 1 .. 8m, and the source ``ground`` to every ``ground.*`` input."""
    out = []
    for m in range(1, n_vehicles + 1):
        veh = f"veh{m}"
        for k in range(1, 9):
            i = 8 * (m - 1) + k
            out += [ConnectionSpec(veh, f"wheel[{k}].{q}", "bridge", f"contact[{i}].{q}")
                    for q in _FORWARD]
            out.append(ConnectionSpec(veh, f"wheel[{k}].on_bridge", "bridge",
                                      f"contact[{i}].active"))
            out += [ConnectionSpec("bridge", f"contact[{i}].{q}", veh, f"wheel[{k}].{q}")
                    for q in _RAIL]
    for target in ["bridge", *(f"veh{m}" for m in range(1, n_vehicles + 1))]:
        out += [ConnectionSpec("ground", name, target, name) for name in GROUND_OUTPUTS]
    return out


@dataclass(frozen=True)
class TrainOnBridge:
    """A train of identical vehicles on the bridge.

    Attributes
    ----------
    n_vehicles
        Number of vehicles.
    s_front0
        Front end of the first vehicle at t = 0, arc length along the track from the bridge
        start [m].
    curved
        The paper's curved deck (R = 750 m, cant as given) or the same deck straight.
    cant
        Track cant on the curved deck [rad] (0 on the straight one).
    speed_mps, spacing_m
        Running speed [m/s]; distance between vehicle fronts [m].
    contact
        ``"rigid"`` or ``"hertz"``.
    ground_acc
        Ground acceleration (east, north, up) [m/s²] at time t [s].
    damping_ratio
        Rayleigh damping ratio of the bridge at 1.5 and 10 Hz.
    integrator, n_modes
        Bridge integrator (``"full"`` or ``"modal"``) and modal basis size.
    work_dir
        Folder for the straight deck's parameter file.
    """

    n_vehicles: int = 2
    s_front0: float = 60.0
    curved: bool = True
    cant: float = 0.105
    speed_mps: float = 33.33
    spacing_m: float = 25.0
    contact: str = "rigid"
    ground_acc: Callable[[float], NDArray] = field(default=no_ground_motion)
    damping_ratio: float = 0.02
    integrator: str = "full"
    n_modes: int = 0
    work_dir: Path | None = None
    track: int = 1
    approach_length: float = 100.0
    line_length: float = 600.0
    vehicle: str = "pioneer"
    friction: float = 0.3

    # -- geometry ----------------------------------------------------------------------------
    @property
    def radius(self) -> float:
        """Plan radius of the deck axis [m] (inf when straight)."""
        return 750.0 if self.curved else math.inf

    @property
    def track_cant(self) -> float:
        """Cant of the track [rad]."""
        return self.cant if self.curved else 0.0

    def bridge_parameters(self) -> BridgeParameters:
        """The paper bridge, or the same deck straight and without cant."""
        return BridgeParameters.from_toml(self.bridge_parameter_file())

    def bridge_parameter_file(self) -> Path:
        """Parameter file of the deck (the paper's file, or a straight copy in ``work_dir``)."""
        if self.curved:
            return _PAPER_TOML
        if self.work_dir is None:
            raise ValueError("a straight deck needs work_dir for its parameter file")
        text = _PAPER_TOML.read_text()
        text = re.sub(r"(?m)^radius = .*$", "radius = inf", text, count=1)
        text = re.sub(r"(?m)^cant = .*$", "cant = 0.0", text, count=1)
        path = Path(self.work_dir) / "straight_bridge.toml"
        path.write_text(text)
        return path

    def track_offset(self, params: BridgeParameters) -> float:
        """Lateral offset of the train's track from the deck axis [m]."""
        return float(params.track_offsets[self.track - 1])

    def vehicle_start_values(self, m: int, params: BridgeParameters) -> dict:
        """Numeric parameters of the vehicle slave of vehicle m (0-based)."""
        return {"speed": self.speed_mps,
                "s_front0": self.s_front0, "position_in_train": m + 1,
                "vehicle_spacing": self.spacing_m, "track": self.track,
                "track_offset": self.track_offset(params),
                "radius": self.radius if self.curved else 0.0, "cant": self.track_cant,
                "approach_length": self.approach_length, "bridge_length": params.length,
                "line_length": self.line_length, "friction": self.friction,
                "azimuth_bridge_start": params.azimuth0}

    def bridge_start_values(self) -> dict:
        """Numeric parameters of the bridge slave."""
        return {"n_modes": self.n_modes,
                "damping_ratio": self.damping_ratio, "damping_f1": 1.5, "damping_f2": 10.0}

    # -- the two solvers ---------------------------------------------------------------------
    def bridge_model(self, params: BridgeParameters) -> BridgeModel:
        """The bridge model the bridge slave builds from :meth:`bridge_start_values`."""
        damping = RayleighDamping((self.damping_ratio,) * 2, (1.5, 10.0))
        return BridgeModel(params, integrator=self.integrator, n_modes=self.n_modes or None,
                           damping=damping)

    def vehicle_models(self, params: BridgeParameters
                       ) -> tuple[list[VehicleModel], list[tuple[float, float]]]:
        """The vehicle models and, per vehicle, the bridge stretch (s_start, s_end) of its
        line, as the vehicle slave builds them."""
        line = Alignment.circular_through(
            self.radius, self.line_length, params.azimuth0, self.approach_length,
            cant=self.track_cant).track(self.track_offset(params))
        start = float(line.s(self.approach_length))
        end = float(line.s(self.approach_length + params.length))
        vp = VehicleParameters.load(self.vehicle)
        models = [VehicleModel(vp, line, self.speed_mps,
                               self.s_front0 - m * self.spacing_m + start, contact=self.contact,
                               friction=self.friction, track_index=self.track)
                  for m in range(self.n_vehicles)]
        return models, [(start, end)] * self.n_vehicles

    def monolithic(self, tolerance: float = 1e-10, max_iterations: int = 50
                   ) -> MonolithicSystem:
        """The monolithic system of this setup."""
        params = self.bridge_parameters()
        vehicles, spans = self.vehicle_models(params)
        return MonolithicSystem(self.bridge_model(params), vehicles, self.ground_acc,
                                tolerance, max_iterations, bridge_spans=spans)

    def coupled_system(self) -> CoupledSystem:
        """The co-simulation of this setup: in-process slaves ``ground``, ``veh1..``,
        ``bridge``, declared in that order, which is the order a Gauss–Seidel scheme without
        an order of its own steps them in (:func:`~cosim.master.coupling.gauss_seidel_order`
        breaks the bridge–vehicle cycle by declaration order): the study's order."""
        params = self.bridge_parameters()
        bridge = CosimBridge(instance_name="bridge", n_contacts=8 * self.n_vehicles)
        # String parameters are not master variables: set on the slave before it starts
        bridge.parameter_file = str(self.bridge_parameter_file())
        bridge.integrator = self.integrator
        subsystems = [InProcessSubsystem(GroundMotionSource(self.ground_acc), "ground")]
        start = {"bridge": self.bridge_start_values()}
        for m in range(self.n_vehicles):
            name = f"veh{m + 1}"
            vehicle = CosimVehicle(instance_name=name)
            vehicle.vehicle, vehicle.contact = self.vehicle, self.contact
            subsystems.append(InProcessSubsystem(SlaveProcess(vehicle), name))
            start[name] = self.vehicle_start_values(m, params)
        subsystems.append(InProcessSubsystem(SlaveProcess(bridge), "bridge"))
        return CoupledSystem(subsystems, train_connections(self.n_vehicles), start)

    def coupled_fmus(self, bridge_fmu: Path, vehicle_fmu: Path) -> CoupledSystem:
        """The co-simulation of this setup with the bridge and vehicle FMUs (the bridge FMU
        built with at least 8·n_vehicles slots) and the in-process ground source, declared
        as in :meth:`coupled_system`."""
        from cosim.master.fmu import FmuSubsystem

        params = self.bridge_parameters()
        subsystems = [InProcessSubsystem(GroundMotionSource(self.ground_acc), "ground")]
        start = {"bridge": {**self.bridge_start_values(),
                            "parameter_file": str(self.bridge_parameter_file()),
                            "integrator": self.integrator}}
        for m in range(self.n_vehicles):
            name = f"veh{m + 1}"
            subsystems.append(FmuSubsystem(vehicle_fmu, name))
            start[name] = {**self.vehicle_start_values(m, params), "vehicle": self.vehicle,
                           "contact": self.contact}
        subsystems.append(FmuSubsystem(bridge_fmu, "bridge"))
        return CoupledSystem(subsystems, train_connections(self.n_vehicles), start)
