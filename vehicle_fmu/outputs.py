"""Quantities derived from a vehicle state: wheel–rail indices and car-body floor accelerations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.contact import ContactGeometry
from vehicle_fmu.frames import TrajectoryFrames
from vehicle_fmu.layout import Layout
from vehicle_fmu.newton_kernel import floor_kinematics, wheel_indices
from vehicle_fmu.state import VehicleState, WheelForces

__all__ = ["FloorPoints", "floor_acceleration", "wheel_outputs"]

_CAR_SLOTS = ("x", "y", "z", "roll", "pitch", "yaw")


def wheel_outputs(
    geometry: ContactGeometry,
    state: VehicleState,
    creep: NDArray,
    creepage: NDArray,
    static_loads: NDArray,
    floor: NDArray,
) -> WheelForces:
    """Forces on the rails and the safety indices of each wheel.

    Parameters
    ----------
    geometry
        The vehicle's contact geometry (sides, conicity, the normal forces' turn).
    state
        The state whose normal forces N (vertical components) and wheelset rolls are used.
    creep, creepage
        (Fx, Fy, Mz) on each wheel and (ξx, ξy, φ), shape (n, 3).
    static_loads
        P_static of each wheel [N], shape (n,).
    floor
        Car-body floor accelerations, shape (3, 2) (see :func:`floor_acceleration`).
    """
    n = len(state.normal_force)
    force, indices = np.empty((n, 3)), np.empty((4, n))
    wheel_indices(state.normal_force, np.asarray(creep, dtype=float), geometry.side,
                  geometry.conicity, np.asarray(static_loads, dtype=float), state.q,
                  geometry.wheel_roll, geometry.tilt, force, indices)
    return WheelForces(
        t=state.t,
        force=force,
        vertical_load=indices[0],
        lateral_force=indices[1],
        derailment_factor=indices[2],
        offload_factor=indices[3],
        in_contact=state.normal_force > 0.0,
        contact_lost_at=state.contact_lost_at.copy(),
        creepage=creepage,
        floor_acceleration=floor,
    )


@dataclass(frozen=True)
class FloorPoints:
    """The car body's floor points above the front bogie, the centre and the rear bogie.

    Build with :meth:`build`; :meth:`acceleration` evaluates them for one state.

    Attributes
    ----------
    dofs
        DOF indices of the car body's x, y, z, roll, pitch, yaw, shape (6,); empty without
        a car body.
    car
        Body number of the car body (−1 without one).
    height
        Static height of the car body's CG above the track plane [m].
    arms
        The floor points from the car body's CG in its frame [m], shape (3, 3).
    speed, gravity
        v [m/s] and g [m/s²].
    """

    dofs: NDArray
    car: int
    height: float
    arms: NDArray
    speed: float
    gravity: float

    @classmethod
    def build(cls, layout: Layout, speed: float, gravity: float, bogie_semi_spacing: float,
              floor_above_cg: float) -> FloorPoints:
        """Floor points of ``layout`` (arguments as for :func:`floor_acceleration`)."""
        arms = np.zeros((3, 3))
        arms[:, 0] = bogie_semi_spacing, 0.0, -bogie_semi_spacing
        arms[:, 2] = floor_above_cg
        if "car" not in layout.body_names:
            return cls(np.zeros(0, dtype=np.int64), -1, 0.0, arms, float(speed), float(gravity))
        car = layout.body_names.index("car")
        dofs = np.array([layout.slot_of(car, s) for s in _CAR_SLOTS], dtype=np.int64)
        return cls(dofs, car, float(layout.height[car]), arms, float(speed), float(gravity))

    def acceleration(self, frames: TrajectoryFrames, state: VehicleState,
                     ground_acc: NDArray) -> NDArray:
        """The floor accelerations of :func:`floor_acceleration`, shape (3, 2) ((0, 2)
        without a car body)."""
        if self.car < 0:
            return np.zeros((0, 2))
        out = np.empty((3, 2))
        car = self.car
        floor_kinematics(state.q, state.qd, state.qdd, self.dofs, frames.omega[car],
                         frames.omega_rate[car], frames.rotation[car],
                         np.asarray(ground_acc, dtype=float), self.speed, self.gravity,
                         self.height, self.arms, out)
        return out


def floor_acceleration(
    layout: Layout,
    frames: TrajectoryFrames,
    state: VehicleState,
    speed: float,
    gravity: float,
    ground_acc: NDArray,
    bogie_semi_spacing: float,
    floor_above_cg: float,
) -> NDArray:
    """Floor accelerations of the car body above the front bogie, the centre and the rear bogie.

    The absolute acceleration of each floor point (trajectory-frame terms, body rotation and the
    ground acceleration) minus gravity, in the car body's track frame T, less its value at rest
    on level track: columns (lateral y_T, vertical z_T) [m/s²], shape (3, 2). ``floor_above_cg``
    is the floor height minus the car body's CG height [m]. Empty (0, 2) without a car body.
    A model evaluating them every step keeps a :class:`FloorPoints` instead.
    """
    points = FloorPoints.build(layout, speed, gravity, bogie_semi_spacing, floor_above_cg)
    return points.acceleration(frames, state, ground_acc)
