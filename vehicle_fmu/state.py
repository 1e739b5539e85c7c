"""Values exchanged with a :class:`~vehicle_fmu.model.VehicleModel`: its state and its outputs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["VehicleState", "WheelForces"]


@dataclass(frozen=True)
class VehicleState:
    """State of one vehicle at time t (a value: ``step`` returns a new one).

    Attributes
    ----------
    t
        Time [s], ``t0 + k·h``.
    q, qd, qdd
        The n_dof coordinates relative to the moving trajectory frames [m, rad], their first
        and second time derivatives, shape (n_dof,).
    normal_force
        Vertical component N of each wheel's normal force [N], shape (n_wheels,).
    q_prev, qd_prev
        q and q̇ one step earlier (the BDF2 history), shape (n_dof,).
    h_prev
        Size of that step [s]; 0 when there is no history (the next step is backward Euler).
    t0, k
        Time grid of the current step size: t = t0 + k·h_prev.
    contact_lost_at
        First time each wheel's normal force was not positive [s], NaN if never, shape
        (n_wheels,).
    """

    t: float
    q: NDArray
    qd: NDArray
    qdd: NDArray
    normal_force: NDArray
    q_prev: NDArray
    qd_prev: NDArray
    h_prev: float
    t0: float
    k: int
    contact_lost_at: NDArray

    @classmethod
    def of_arrays(cls, t: float, q: NDArray, qd: NDArray, qdd: NDArray, normal_force: NDArray,
                  q_prev: NDArray, qd_prev: NDArray, h_prev: float, t0: float, k: int,
                  contact_lost_at: NDArray) -> VehicleState:
        """A state from values that already have the fields' types (float64 arrays of the
        documented shapes, a float ``h_prev``): the same object as the constructor's, set up
        without the frozen dataclass's per-field assignment (the compiled step's hot path)."""
        state = object.__new__(cls)
        state.__dict__.update(t=t, q=q, qd=qd, qdd=qdd, normal_force=normal_force,
                              q_prev=q_prev, qd_prev=qd_prev, h_prev=h_prev, t0=t0, k=k,
                              contact_lost_at=contact_lost_at)
        return state


@dataclass(frozen=True)
class WheelForces:
    """End-of-step contact forces of one vehicle's n wheels, and derived indices.

    Attributes
    ----------
    t
        Time [s].
    force
        Force exerted by each wheel on the rail, components (Fx, Fy, Fz) in T [N], shape
        (n, 3); Fz < 0 when the wheel presses down.
    vertical_load
        P = −Fz [N] (positive in compression), shape (n,).
    lateral_force
        Q [N], the lateral force on the rail, positive towards the field side (outwards:
        +y_T for a left wheel, −y_T for a right one), i.e. Q = σ·Fy of ``force`` with σ = +1
        for a left wheel, −1 for a right one, shape (n,).
    derailment_factor
        Q/P, shape (n,) (NaN where P ≤ 0).
    offload_factor
        ΔP/P_static = (P_static − P)/P_static, shape (n,).
    in_contact
        Whether the normal force is positive, shape (n,).
    contact_lost_at
        First time each wheel lost contact [s], NaN if never, shape (n,).
    creepage
        (ξx, ξy, φ) per wheel [–, –, 1/m], shape (n, 3).
    floor_acceleration
        Car-body floor accelerations (lateral y_T, vertical z_T) [m/s²] above the front bogie,
        at the centre and above the rear bogie, shape (3, 2): the specific force (absolute
        acceleration minus gravity) minus its value at rest on level track, i.e. lateral =
        uncompensated lateral acceleration in steady curving, vertical = 0 at rest. Empty
        (0, 2) for a model without car body.
    """

    t: float
    force: NDArray
    vertical_load: NDArray
    lateral_force: NDArray
    derailment_factor: NDArray
    offload_factor: NDArray
    in_contact: NDArray
    contact_lost_at: NDArray
    creepage: NDArray
    floor_acceleration: NDArray

    @classmethod
    def of_arrays(cls, t: float, force: NDArray, vertical_load: NDArray,
                  lateral_force: NDArray, derailment_factor: NDArray, offload_factor: NDArray,
                  in_contact: NDArray, contact_lost_at: NDArray, creepage: NDArray,
                  floor_acceleration: NDArray) -> WheelForces:
        """Wheel forces from values that already have the fields' types (float64 arrays, a
        boolean ``in_contact``): the same object as the constructor's, without its
        conversions (the compiled step's hot path)."""
        forces = object.__new__(cls)
        forces.__dict__.update(
            t=t, force=force, vertical_load=vertical_load, lateral_force=lateral_force,
            derailment_factor=derailment_factor, offload_factor=offload_factor,
            in_contact=in_contact, contact_lost_at=contact_lost_at, creepage=creepage,
            floor_acceleration=floor_acceleration)
        return forces

    @property
    def total(self) -> NDArray:
        """Sum of the wheels' forces on the rails (T components of each wheel) [N], (3,)."""
        return self.force.sum(axis=0)

    def __post_init__(self) -> None:
        for name in ("force", "vertical_load", "lateral_force", "creepage"):
            value = getattr(self, name)
            if type(value) is not np.ndarray or value.dtype != np.float64:
                object.__setattr__(self, name, np.asarray(value, dtype=float))
