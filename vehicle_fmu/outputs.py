"""Quantities derived from a vehicle state: wheel–rail indices and car-body floor accelerations."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.contact import ContactGeometry
from vehicle_fmu.frames import TrajectoryFrames, cross, skew
from vehicle_fmu.layout import Layout
from vehicle_fmu.state import VehicleState, WheelForces

__all__ = ["floor_acceleration", "wheel_outputs"]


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
        The vehicle's contact geometry (sides, conicity).
    state
        The state whose normal forces N (vertical components) are used.
    creep, creepage
        (Fx, Fy, Mz) on each wheel and (ξx, ξy, φ), shape (n, 3).
    static_loads
        P_static of each wheel [N], shape (n,).
    floor
        Car-body floor accelerations, shape (3, 2) (see :func:`floor_acceleration`).
    """
    on_wheel = geometry.wheel_forces(state.normal_force, creep)
    p = on_wheel[:, 2]
    q_lat = geometry.side * on_wheel[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        derail = np.where(p > 0, q_lat / p, np.nan)
    return WheelForces(
        t=state.t,
        force=-on_wheel,
        vertical_load=p,
        lateral_force=q_lat,
        derailment_factor=derail,
        offload_factor=(static_loads - p) / static_loads,
        in_contact=state.normal_force > 0.0,
        contact_lost_at=state.contact_lost_at.copy(),
        creepage=creepage,
        floor_acceleration=floor,
    )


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
    """
    if "car" not in layout.body_names:
        return np.zeros((0, 2))
    car = layout.body_names.index("car")
    idx = [layout.slot_of(car, s) for s in ("x", "y", "z", "roll", "pitch", "yaw")]
    q, qd, qdd = state.q[idx], state.qd[idx], state.qdd[idx]
    om, om_rate, rot = frames.omega[car], frames.omega_rate[car], frames.rotation[car]
    v = speed
    p = q[:3] + np.array([0.0, 0.0, layout.height[car]])
    w_om = skew(om)
    acc_cg = (qdd[:3] + 2 * v * w_om @ qd[:3] + v**2 * (skew(om_rate) + w_om @ w_om) @ p
              + v**2 * cross(om, [1.0, 0.0, 0.0]) + rot.T @ ground_acc)
    gravity_t = rot.T @ np.array([0.0, 0.0, -gravity])
    omega = v * om + qd[3:]
    alpha = v**2 * om_rate + qdd[3:]
    arms = np.zeros((3, 3))
    arms[:, 0] = bogie_semi_spacing, 0.0, -bogie_semi_spacing
    arms[:, 2] = floor_above_cg
    a = acc_cg + cross(alpha, arms) + cross(omega, cross(omega, arms))
    specific = a - gravity_t
    return np.column_stack([specific[:, 1], specific[:, 2] - gravity])
