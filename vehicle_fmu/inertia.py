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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.frames import TrajectoryFrames, cross, skew
from vehicle_fmu.layout import Layout

__all__ = ["FrameLoads", "body_loads"]


@dataclass(frozen=True)
class FrameLoads:
    """The loads of :func:`body_loads` split by what fixes them, for one set of frames.

    Everything but the gyroscopic moments is affine in (q, q̇, a_g) with coefficients fixed
    by the frames, the speed and gravity; a time step evaluates the loads repeatedly with the
    same frames, so these are computed once (:meth:`build`) and :meth:`evaluate` adds the
    state-dependent parts. Shapes are per body (nb, 6) or (nb, 6, 6) over the six slots.

    Attributes
    ----------
    constant
        Loads at q = q̇ = 0, a_g = 0 without the gyroscopic moments (gravity, centrifugal
        terms of the static heights, −I·v²·Ω') [N, N·m], (nb, 6).
    ground
        ∂load/∂a_g: −m·Rᵀ on the translations, (nb, 3, 3).
    d_dq
        ∂load/∂q (translations: −m·v²(Ω̃' + Ω̃Ω̃)), (nb, 6, 6).
    d_dqd
        ∂load/∂q̇ without the gyroscopic part (translations: −2v·m·Ω̃), (nb, 6, 6).
    frame_rate
        v·Ω, the frames' angular velocity [rad/s], (nb, 3).
    inertia, spin_momentum
        Principal inertia [kg·m²], (nb, 3), and the wheelsets' spin momentum I_s·v/r0 about
        their axle (y) [kg·m²/s], (nb,).
    """

    constant: NDArray
    ground: NDArray
    d_dq: NDArray
    d_dqd: NDArray
    frame_rate: NDArray
    inertia: NDArray
    spin_momentum: NDArray

    @classmethod
    def build(cls, layout: Layout, frames: TrajectoryFrames, speed: float, spin_rate: float,
              gravity: float) -> FrameLoads:
        """The frame-fixed parts (arguments as for :func:`body_loads`)."""
        nb = layout.n_bodies
        m = layout.mass
        om, om_rate = frames.omega, frames.omega_rate
        w_om, w_rate = skew(om), skew(om_rate)
        k_tr = speed**2 * (w_rate + w_om @ w_om)
        height = np.zeros((nb, 3))
        height[:, 2] = layout.height
        gamma0 = k_tr @ height[:, :, None]
        gamma0 = gamma0[:, :, 0] + speed**2 * cross(om, np.array([1.0, 0.0, 0.0]))
        weight = m[:, None] * np.einsum("nji,j->ni", frames.rotation,
                                        np.array([0.0, 0.0, -gravity]))
        inertia = layout.inertia
        constant = np.concatenate([-m[:, None] * gamma0 + weight,
                                   -(inertia * speed**2 * om_rate)], axis=1)
        ground = -m[:, None, None] * np.transpose(frames.rotation, (0, 2, 1))
        dq = np.zeros((nb, 6, 6))
        dqd = np.zeros((nb, 6, 6))
        dq[:, :3, :3] = -m[:, None, None] * k_tr
        dqd[:, :3, :3] = -2 * speed * m[:, None, None] * w_om
        return cls(constant, ground, dq, dqd, speed * om, inertia,
                   layout.spin_inertia * spin_rate)

    def gyroscopic(self, qd_rot: NDArray) -> tuple[NDArray, NDArray]:
        """Gyroscopic moments −ω × (I·ω + h_s) with ω = v·Ω + θ̇ for body rotation rates θ̇
        (nb, 3), and their derivative with respect to θ̇ (nb, 3, 3)."""
        omega = self.frame_rate + qd_rot
        momentum = self.inertia * omega
        momentum[:, 1] += self.spin_momentum
        moment = -cross(omega, momentum)
        return moment, -(skew(omega) * self.inertia[:, None, :] - skew(momentum))

    def evaluate(self, q: NDArray, qd: NDArray, ground_acc: NDArray
                 ) -> tuple[NDArray, NDArray, NDArray]:
        """Loads and derivative blocks at body-slot coordinates q, q̇ (nb, 6): the result of
        :func:`body_loads`."""
        lin = self.d_dq @ q[:, :, None] + self.d_dqd @ qd[:, :, None]
        load = self.constant + lin[:, :, 0]
        load[:, :3] += self.ground @ np.asarray(ground_acc, dtype=float)
        moment, d_rot = self.gyroscopic(qd[:, 3:])
        load[:, 3:] += moment
        dqd = self.d_dqd.copy()
        dqd[:, 3:, 3:] = d_rot
        return load, self.d_dq, dqd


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
    frame_loads = FrameLoads.build(layout, frames, speed, spin_rate, gravity)
    return frame_loads.evaluate(np.asarray(q, dtype=float), np.asarray(qd, dtype=float),
                                ground_acc)
