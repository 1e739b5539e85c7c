"""Values of the monolithic solver: its state and the outputs of one step."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

from numpy.typing import NDArray

from bridge_fmu.model import BridgeState
from cosim.monolithic.compliance import NewtonMatrix
from cosim.monolithic.secant import SecantPairs
from cosim.monolithic.sensitivity import VehicleSensitivity
from vehicle_fmu.contact_data import ContactPoints, RailKinematics
from vehicle_fmu.state import VehicleState, WheelForces

__all__ = ["MonolithicOutputs", "MonolithicState", "TrainOutputs", "VehicleOutputs"]


@dataclass(frozen=True)
class MonolithicState:
    """State of the whole train–bridge system at ``t = t0 + k·h``.

    Attributes
    ----------
    t
        Time [s].
    t0, k, h
        Time grid of the current step size: ``t = t0 + k·h`` (``h`` = 0 before the first
        step).
    bridge
        Bridge state (None without a bridge).
    vehicles
        One state per vehicle, in the order of the solver's vehicle list.
    forces
        Last wheel forces on the rails of all wheels in vehicle order, components in T [N],
        shape (n_wheels_total, 3): with ``force_history``, the predictor of the next step.
    sensitivity
        The vehicles' last interface sensitivities ∂F/∂(rail motion), one per vehicle (or
        None before the first evaluation). They
        only speed up Newton's method (the chord iteration reuses them); the converged
        solution does not depend on them beyond the tolerance.
    newton
        The factored contact Newton matrix ``I − D·G`` of the last step, with the bridge
        compliance ``G`` it was formed with (None before the first step with wheels on the
        bridge). Kept like the sensitivities: it only speeds up Newton's method.
    force_history
        The converged wheel forces of the steps before, newest first, at most two, of the
        same shape as ``forces`` and each one step ``h`` earlier than the one before it
        (empty in the initial state; after a step of a new size only the forces at its
        start). Kept like the sensitivities: the predictor extrapolates from them.
    secant
        The secant pairs of the last contact solves (None before the first step with wheels
        on the bridge; a step without passes them on): the differences of their iterates
        that correct the Newton matrix (:class:`~cosim.monolithic.secant.SecantPairs`).
        Kept like the sensitivities: they only speed up Newton's method.
    """

    t: float
    t0: float
    k: int
    h: float
    bridge: BridgeState | None
    vehicles: tuple[VehicleState, ...]
    forces: NDArray
    sensitivity: tuple[VehicleSensitivity | None, ...]
    newton: NewtonMatrix | None = None
    force_history: tuple[NDArray, ...] = ()
    secant: SecantPairs | None = None


@dataclass(frozen=True)
class VehicleOutputs:
    """End-of-step interface values of one vehicle.

    Attributes
    ----------
    points
        Its wheels' contact points, arc length ``s`` measured along the track from the
        bridge start (negative on the approach), ``active`` = on the bridge.
    forces
        Wheel forces on the rails (components in T) and the derived P, Q, contact flags.
    rail
        Rail motion under each wheel (zeros off the bridge), components (y_T, z_T).
    """

    points: ContactPoints
    forces: WheelForces
    rail: RailKinematics


@dataclass(frozen=True)
class TrainOutputs:
    """The vehicles' end-of-step outputs stacked over the vehicles (leading axis, vehicle
    order), as one array each: the values of their :class:`VehicleOutputs`, bit for bit,
    for a caller that records all vehicles at once. Arrays are read, not written.

    Attributes
    ----------
    force
        Wheel forces on the rails, (nv, nw, 3) [N], components in T.
    floor_acceleration
        Car-body floor accelerations (lateral, vertical) at the floor points, (nv, nf, 2)
        [m/s²] (``WheelForces.floor_acceleration`` of each vehicle).
    in_contact
        Wheels in contact, (nv, nw).
    on_bridge
        Wheels whose contact point is on the bridge, (nv, nw).
    wheelset_dy
        Each wheelset's lateral position relative to the rails under it, (nv, nws) [m]
        (``VehicleModel.wheelset_lateral_position``).
    """

    force: NDArray
    floor_acceleration: NDArray
    in_contact: NDArray
    on_bridge: NDArray
    wheelset_dy: NDArray


@dataclass(frozen=True)
class MonolithicOutputs:
    """What one monolithic step produced.

    Attributes
    ----------
    t
        End-of-step time [s].
    vehicle_outputs
        Builds the vehicles' :class:`VehicleOutputs` (:attr:`vehicles`, built once).
    bridge
        End-of-step bridge state (None without a bridge).
    iterations
        Newton iterations of the step (1 when no wheel is on the bridge).
    residual
        Final residual: max |F − F_vehicle(rail(F))| over the contact forces, relative to
        the largest static wheel load (0 when no wheel is on the bridge).
    jacobian_updates
        How many times the vehicle sensitivities were evaluated in this step.
    compliance_updates
        How many times the bridge compliance was built in this step.
    train
        The vehicles' outputs stacked (:class:`TrainOutputs`) when they were stepped in one
        call, else None.
    """

    t: float
    vehicle_outputs: Callable[[], tuple[VehicleOutputs, ...]] = field(repr=False,
                                                                        compare=False)
    bridge: BridgeState | None
    iterations: int
    residual: float
    jacobian_updates: int
    compliance_updates: int = 0
    train: TrainOutputs | None = None

    @cached_property
    def vehicles(self) -> tuple[VehicleOutputs, ...]:
        """Per vehicle its :class:`VehicleOutputs`, built from :attr:`vehicle_outputs` when
        first read (a caller that records the stacked :attr:`train` needs none of them)."""
        return tuple(self.vehicle_outputs())
