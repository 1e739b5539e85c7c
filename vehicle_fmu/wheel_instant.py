"""The wheels' contact points at one instant as a vehicle FMU publishes them, in one
compiled call (:meth:`vehicle_fmu.model.VehicleModel.published_wheel_points`).

The arc lengths are those of :meth:`~vehicle_fmu.model.VehicleModel.wheel_points`,
``(s_front0 + speed·t) − d_k`` (:func:`vehicle_fmu.model.arc_lengths`), formed with the
same operations in the same order, so the values are the same bit for bit; the rest are
comparisons and copies.

Units: arc lengths [m], speeds [m/s], times [s].
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["published_points"]


@njit(cache=True)
def published_points(s_front0, speed, t, offset, v, y, s_origin, s_low, s_high):
    """Per wheel k (``offset`` (n,): d_k [m] behind the front end, ``v``, ``y`` (n,): its
    speed along the track [m/s] and lateral position [m]): ``outputs[k] = (s_k − s_origin,
    v_k, y_k)`` with ``s_k = (s_front0 + speed·t) − d_k``, and whether ``s_low ≤ s_k ≤
    s_high``. Returns ``(outputs (n, 3), within (n,) bool, count of within)``."""
    n = offset.shape[0]
    front = s_front0 + speed * t
    outputs = np.empty((n, 3))
    within = np.empty(n, dtype=np.bool_)
    count = 0
    for k in range(n):
        s = front - offset[k]
        outputs[k, 0] = s - s_origin
        outputs[k, 1] = v[k]
        outputs[k, 2] = y[k]
        within[k] = s >= s_low and s <= s_high
        if within[k]:
            count += 1
    return outputs, within, count
