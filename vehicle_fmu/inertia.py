"""Inertial, gravitational and seismic loads of rigid bodies in moving trajectory frames.

Body i rides in the frame T(s_i(t)) moving at constant speed v; its coordinates are
p = (x, y, z + h) (origin on the track centre line, h the static height) and small rotations θ.
With the translational velocity transformation L = R(s_i(t)) (orthonormal), eq. (4) of the
paper gives the constant mass m·E for translations and the principal inertia I for the
rotations (H = E to first order in θ). The absolute acceleration in T components is

    Rᵀr̈ = p̈ + γ_R,   γ_R = 2vΩ×ṗ + v²(Ω'×p + Ω×(Ω×p) + Ω×e_x),

(Coriolis, and centrifugal with the frame's curvature terms), and the angular velocity is
ω = vΩ + θ̇, with the spin momentum h_s = I_s·(v/r0)·e_y of a wheelset added, so that eq. (6)
becomes F_v = −m·γ_R and M_v = −(I·v²Ω' + ω × (I·ω + h_s)) (gyroscopic moments included).
Gravity is m·Rᵀg and the seismic load of eq. (7) is −m·Rᵀa_g with a_g the ground acceleration
in G: the frames are carried by the ground, so q is relative to the shaken track.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.frames import TrajectoryFrames, cross, skew
from vehicle_fmu.layout import Layout

__all__ = ["body_loads"]


def body_loads(
    layout: Layout,
    frames: TrajectoryFrames,
    q: NDArray,
    qd: NDArray,
    speed: float,
    spin_rate: float,
    gravity: float,
    ground_acc: NDArray,
) -> tuple[NDArray, NDArray, NDArray]:
    """Loads of every body over its six slots, and their derivatives.

    Parameters
    ----------
    layout, frames
        Bodies and their trajectory frames (one per body).
    q, qd
        Body-slot coordinates and velocities, shape (nb, 6).
    speed
        v [m/s].
    spin_rate
        Nominal wheelset spin v/r0 [rad/s].
    gravity
        g [m/s²].
    ground_acc
        Ground acceleration in G [m/s²], shape (3,).

    Returns
    -------
    load
        Generalised inertial + gravity + seismic loads, shape (nb, 6).
    d_load_dq, d_load_dqd
        Per-body derivative blocks, shape (nb, 6, 6).
    """
    nb = layout.n_bodies
    m = layout.mass
    om, om_rate = frames.omega, frames.omega_rate
    w_om, w_rate = skew(om), skew(om_rate)
    p = q[:, :3].copy()
    p[:, 2] += layout.height
    pd = qd[:, :3]
    k_tr = speed**2 * (w_rate + w_om @ w_om)
    gamma = 2 * speed * np.einsum("nij,nj->ni", w_om, pd) + np.einsum("nij,nj->ni", k_tr, p)
    gamma += speed**2 * cross(om, np.array([1.0, 0.0, 0.0]))
    field = np.array([0.0, 0.0, -gravity]) - np.asarray(ground_acc, dtype=float)
    f_tr = -m[:, None] * gamma + m[:, None] * np.einsum("nji,j->ni", frames.rotation, field)
    inertia = layout.inertia
    omega = speed * om + qd[:, 3:]
    momentum = inertia * omega
    momentum[:, 1] += layout.spin_inertia * spin_rate
    m_rot = -(inertia * speed**2 * om_rate + cross(omega, momentum))
    load = np.concatenate([f_tr, m_rot], axis=1)
    dq = np.zeros((nb, 6, 6))
    dqd = np.zeros((nb, 6, 6))
    dq[:, :3, :3] = -m[:, None, None] * k_tr
    dqd[:, :3, :3] = -2 * speed * m[:, None, None] * w_om
    dqd[:, 3:, 3:] = -(skew(omega) * inertia[:, None, :] - skew(momentum))
    return load, dq, dqd
