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
from numba import njit
from numpy.typing import NDArray

from vehicle_fmu.frames import TrajectoryFrames, cross, skew
from vehicle_fmu.layout import Layout

__all__ = ["FrameLoads", "body_loads", "ground_on_dof"]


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
        constant, ground = np.empty((nb, 6)), np.empty((nb, 3, 3))
        dq, dqd, frame_rate = np.empty((nb, 6, 6)), np.empty((nb, 6, 6)), np.empty((nb, 3))
        _frame_loads(layout.mass, layout.height, layout.inertia, frames.omega,
                     frames.omega_rate, frames.rotation, float(speed), float(gravity),
                     constant, ground, dq, dqd, frame_rate)
        return cls(constant, ground, dq, dqd, frame_rate, layout.inertia,
                   layout.spin_inertia * spin_rate)

    def on_dof(self, dof: NDArray, stiffness: NDArray, damping: NDArray, force: NDArray
               ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """These loads added to an affine force f − K·q − C·q̇ on the degrees of freedom.

        Parameters
        ----------
        dof
            Body slot 6·body + slot of each DOF, shape (n_dof,) (``Layout.dof``).
        stiffness, damping, force
            K, C (n_dof, n_dof) and f (n_dof,) of the affine force (e.g. the suspension).

        Returns
        -------
        force0, ground, stiffness0, damping0
            f + the constant loads (n_dof,); ∂load/∂a_g (n_dof, 3); K − ∂load/∂q and
            C − ∂load/∂q̇ without the gyroscopic part (n_dof, n_dof). New arrays.
        """
        n = len(dof)
        force0, ground = np.empty(n), np.empty((n, 3))
        stiffness0, damping0 = np.empty((n, n)), np.empty((n, n))
        _loads_on_dof(np.asarray(dof, dtype=np.int64), self.constant, self.ground, self.d_dq,
                      self.d_dqd, stiffness, damping, force, force0, ground, stiffness0,
                      damping0)
        return force0, ground, stiffness0, damping0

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


def ground_on_dof(dof: NDArray, mass: NDArray, rotation: NDArray) -> NDArray:
    """∂load/∂a_g on the degrees of freedom alone: the ``ground`` of
    :meth:`FrameLoads.on_dof` (the same values, bit for bit) without the other loads.

    Parameters
    ----------
    dof
        Body slot 6·body + slot of each DOF, shape (n_dof,) (``Layout.dof``), int64.
    mass
        Body masses [kg], shape (nb,).
    rotation
        The bodies' trajectory frames in G, shape (nb, 3, 3).

    Returns
    -------
    ndarray, shape (n_dof, 3)
        −m·Rᵀ rows on the translations, zero on the rotations [kg].
    """
    out = np.empty((len(dof), 3))
    _ground_on_dof(dof, mass, rotation, out)
    return out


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


@njit(cache=True)
def _frame_loads(mass, height, inertia, omega, omega_rate, rotation, speed, gravity,
                 constant, ground, dq, dqd, frame_rate):
    """Kernel of :meth:`FrameLoads.build`: with K_tr = v²(Ω̃' + Ω̃Ω̃), the constant loads
    −m(K_tr·h·e_z + v²Ω×e_x) + m·Rᵀg and −I·v²Ω', ground −m·Rᵀ, ∂/∂q −m·K_tr and
    ∂/∂q̇ −2v·m·Ω̃ on the translations."""
    v2 = speed**2
    w_om = np.empty((3, 3))
    w_rate = np.empty((3, 3))
    k_tr = np.empty((3, 3))
    for n in range(mass.shape[0]):
        m = mass[n]
        _skew_into(omega[n], w_om)
        _skew_into(omega_rate[n], w_rate)
        dq[n] = 0.0
        dqd[n] = 0.0
        for a in range(3):
            for b in range(3):
                square = w_om[a, 0] * w_om[0, b] + w_om[a, 1] * w_om[1, b] \
                    + w_om[a, 2] * w_om[2, b]
                k_tr[a, b] = v2 * (w_rate[a, b] + square)
                dq[n, a, b] = -m * k_tr[a, b]
                dqd[n, a, b] = -2.0 * speed * m * w_om[a, b]
                ground[n, a, b] = -m * rotation[n, b, a]
        # gamma0 = K_tr·(0, 0, h) + v²·Ω × e_x, with Ω × e_x = (0, Ω3, −Ω2)
        gamma = (k_tr[0, 2] * height[n], k_tr[1, 2] * height[n] + v2 * omega[n, 2],
                 k_tr[2, 2] * height[n] - v2 * omega[n, 1])
        for a in range(3):
            constant[n, a] = -m * gamma[a] + m * (rotation[n, 2, a] * -gravity)
            constant[n, 3 + a] = -(inertia[n, a] * v2 * omega_rate[n, a])
            frame_rate[n, a] = speed * omega[n, a]


@njit(cache=True)
def _skew_into(v, out):
    out[0, 0], out[0, 1], out[0, 2] = 0.0, -v[2], v[1]
    out[1, 0], out[1, 1], out[1, 2] = v[2], 0.0, -v[0]
    out[2, 0], out[2, 1], out[2, 2] = -v[1], v[0], 0.0


@njit(cache=True)
def _loads_on_dof(dof, constant, ground, dq, dqd, stiffness, damping, force, force0,
                  ground0, stiffness0, damping0):
    """Kernel of :meth:`FrameLoads.on_dof` (per-body blocks onto the DOF)."""
    n = dof.shape[0]
    for i in range(n):
        body, slot = dof[i] // 6, dof[i] % 6
        force0[i] = constant[body, slot] + force[i]
        for c in range(3):
            ground0[i, c] = ground[body, slot, c] if slot < 3 else 0.0
        for j in range(n):
            if dof[j] // 6 == body:
                stiffness0[i, j] = stiffness[i, j] - dq[body, slot, dof[j] % 6]
                damping0[i, j] = damping[i, j] - dqd[body, slot, dof[j] % 6]
            else:
                stiffness0[i, j] = stiffness[i, j]
                damping0[i, j] = damping[i, j]


@njit(cache=True)
def _ground_on_dof(dof, mass, rotation, out):
    """Kernel of :func:`ground_on_dof`: −m·R[:, slot] on the translations, as
    :func:`_frame_loads` and :func:`_loads_on_dof` form it."""
    for i in range(dof.shape[0]):
        body, slot = dof[i] // 6, dof[i] % 6
        m = mass[body]
        for c in range(3):
            out[i, c] = -m * rotation[body, c, slot] if slot < 3 else 0.0
