"""The azimuth-dependent instant arguments of several vehicles on uniform track in one
compiled call (the per-step part of :meth:`VehicleModel._uniform_instant` for a batch).

On a tangent or a circular arc only two of a step's instant arguments change from one
instant to the next: the ground-acceleration coupling −m·Rᵀ on the degrees of freedom and
the car body's rotation (``VehicleModel._uniform_instant`` says why). For each vehicle this
kernel forms its bodies' arc lengths at the end of the step (:func:`vehicle_fmu.model.
arc_lengths`), tests that the track is uniform around them and forms their frames
(:func:`vehicle_fmu.track._uniform_frames`), and from the frames the two arguments
(:func:`vehicle_fmu.inertia._ground_on_dof`, the car body's row): the same functions on the
same numbers, so the same values bit for bit as each vehicle's own call
(``tests/unit/test_vehicle_batch_instants.py``).

Units: arc lengths [m], speeds [m/s], times [s], masses [kg], curvature [1/m], cant [rad].
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vehicle_fmu.inertia import _ground_on_dof
from vehicle_fmu.track import _uniform_frames

__all__ = ["uniform_instants"]


@njit(cache=True)
def uniform_instants(s_front0, speed, t_new, offset, margin, grid, svals, line_offset,
                     segments, dof, mass, car, uniform, curvature, cant, ground,
                     car_rotation):
    """The uniform-track instant of each of nv vehicles on one track line.

    Parameters
    ----------
    s_front0, speed, t_new
        Per vehicle (nv,): the front's arc length at t = 0 [m], the speed [m/s] and the
        end time of the step [s].
    offset
        Per vehicle the offsets of its bodies behind the front (nv, nb) [m].
    margin
        Length [m] the track must stay uniform beyond the first and the last body.
    grid, svals, line_offset, segments
        The track line's σ(s) table, lateral offset [m] and segment table
        (``TrackLine.kernel_tables``).
    dof, mass, car
        Per vehicle its DOFs' body slots (nv, n_dof), body masses (nv, nb) [kg] and car
        body index (nv,) (−1: none).

    Outputs (written for the vehicles with ``uniform[m]``; the others' rows are left as
    they were): ``uniform`` (nv,) whether the track is uniform around the vehicle,
    ``curvature`` and ``cant`` (nv,) those of the stretch [1/m, rad], ``ground``
    (nv, n_dof, 3) −m·Rᵀ on the DOFs [kg] and ``car_rotation`` (nv, 3, 3) the car body's
    frame (unwritten without a car body).
    """
    nb = offset.shape[1]
    s = np.empty(nb)
    kappa = np.empty(nb)
    phi = np.empty(nb)
    frame = np.empty((nb, 3, 3))
    for m in range(t_new.shape[0]):
        front = s_front0[m] + speed[m] * t_new[m]
        for i in range(nb):
            s[i] = front - offset[m, i]
        uniform[m] = _uniform_frames(s, margin, grid, svals, line_offset, segments, kappa,
                                     phi, frame)
        if not uniform[m]:
            continue
        curvature[m] = kappa[0]
        cant[m] = phi[0]
        _ground_on_dof(dof[m], mass[m], frame, ground[m])
        if car[m] >= 0:
            car_rotation[m] = frame[car[m]]
