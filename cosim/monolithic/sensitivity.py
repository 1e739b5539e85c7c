"""Interface sensitivity of one vehicle step: ∂(wheel forces)/∂(rail motion), by differences.

The vehicle step maps the end-of-step rail motion under its wheels (per wheel u_y, u_z, v_y,
v_z, a_y, a_z, the velocity along the track v_x and the yaw θ) to the end-of-step wheel forces (per
wheel F_x, F_y, F_z). Newton's method of the monolithic solver needs the derivative of this
map; it is taken by forward differences of the vehicle's own step (its internal Newton
iteration converged far below the perturbations), only for the wheels on the bridge (the
others see rigid rails).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.batch import VehicleBatch
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.state import VehicleState

__all__ = ["RAIL_COMPONENTS", "VehicleSensitivity", "pack_rail", "rail_sensitivity", "unpack_rail"]

RAIL_COMPONENTS = 8
"""Rail-motion values per wheel: (u_y, u_z, v_y, v_z, a_y, a_z, v_x, θ)."""

_STEPS = np.array([1e-7, 1e-7, 1e-5, 1e-5, 1e-3, 1e-3, 1e-5, 1e-7])
"""Difference steps [m, m, m/s, m/s, m/s², m/s², m/s, rad]. The largest force change they
cause is 0.04–1.9 N (Pioneer vehicle on the curved track, steps of 0.0625–5 ms): steps ten
times smaller change the u_y and a_y columns by 20–40 %, ten times larger ones change D by
at most 3e-4, so they lie about a decade above the vehicle step's convergence noise. The
v_x step moves the longitudinal creepage by 3e-7 as the v_y step moves the lateral one, and
the θ step moves the lateral creepage by 1e-7 (about 1 N of creep force). D only steers the
iteration (the residual decides convergence): its error costs iterations, not accuracy."""


def pack_rail(rail: RailKinematics) -> NDArray:
    """Rail motion as one array (n, 8): (u_y, u_z, v_y, v_z, a_y, a_z, v_x, θ) per wheel
    (:meth:`RailKinematics.packed`)."""
    return rail.packed()


def unpack_rail(values: NDArray) -> RailKinematics:
    """Inverse of :func:`pack_rail` for an array (n, 8) (:meth:`RailKinematics.of_packed`)."""
    return RailKinematics.of_packed(values)


def rail_sensitivity(
    vehicle: VehicleModel, state: VehicleState, h: float, rail: NDArray, ground_acc: NDArray,
    wheels: NDArray, forces: NDArray | None = None, batch: VehicleBatch | None = None,
) -> NDArray:
    """∂F/∂r of one vehicle step at the rail motion ``rail``.

    Parameters
    ----------
    vehicle, state, h, ground_acc
        The step (model, start state, step size [s], end-of-step ground acceleration in G
        [m/s²]).
    rail
        Rail motion at which to differentiate, shape (n_wheels, 8) (see :func:`pack_rail`).
    wheels
        Boolean mask (n_wheels,): differentiate only with respect to these wheels' rail
        motion (the other columns are zero).
    forces
        Wheel forces (n_wheels, 3) of the step at ``rail``, if already known.
    batch
        The vehicle alone as a :class:`~vehicle_fmu.batch.VehicleBatch` that reproduces
        its step (``reproduces_steps``): the steps are then its compiled calls from one set
        of instant arguments (the same results bit for bit, without a dispatch of the
        step's 84 arguments each). Default: :meth:`VehicleModel.step`.

    Returns
    -------
    ndarray, shape (n_wheels·3, n_wheels·8)
        Row 3k + c: force component c of wheel k; column 8k' + j: rail value j of wheel k'.
    """
    n = vehicle.n_wheels
    if batch is None:
        def step_forces(values: NDArray) -> NDArray:
            return vehicle.step(state, h, unpack_rail(values), ground_acc)[1].force
    else:
        states = (state,)  # one object: the batch keeps the instant's arguments

        def step_forces(values: NDArray) -> NDArray:
            return batch.step(states, h, values, ground_acc).forces
    if forces is None:
        forces = step_forces(np.asarray(rail, dtype=float))
    base = np.asarray(forces, dtype=float).ravel()
    jac = np.zeros((3 * n, RAIL_COMPONENTS * n))
    flat = np.asarray(rail, dtype=float).ravel()
    for col in np.flatnonzero(np.repeat(np.asarray(wheels, bool), RAIL_COMPONENTS)):
        delta = _STEPS[col % RAIL_COMPONENTS]
        moved = flat.copy()
        moved[col] += delta
        jac[:, col] = (step_forces(moved.reshape(n, -1)).ravel() - base) / delta
    return jac


class VehicleSensitivity:
    """A stored ∂F/∂r of one vehicle, with the step size and the wheels it was taken for.

    Parameters
    ----------
    matrix
        ∂F/∂r, shape (n_wheels·3, n_wheels·8) (see :func:`rail_sensitivity`).
    wheels
        Mask (n_wheels,) of the wheels whose columns were differentiated.
    h
        Step size [s] of the step it was taken for (the derivative depends on h).
    """

    __slots__ = ("h", "matrix", "wheels")

    def __init__(self, matrix: NDArray, wheels: NDArray, h: float) -> None:
        self.matrix = matrix
        self.wheels = np.asarray(wheels, dtype=bool).copy()
        self.h = float(h)

    def covers(self, wheels: NDArray, h: float) -> bool:
        """Whether it holds the columns of every wheel in ``wheels``, for step size ``h``."""
        return self.h == h and bool(np.all(self.wheels[np.asarray(wheels, bool)]))
