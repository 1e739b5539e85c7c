"""Moving trajectory frames: the canted track frame T(s) carried along the track at speed v.

A body's trajectory frame sits on the track centre line at the body's arc length s_i(t) and
is oriented like T(s_i). With ' = d/ds, the frame's angular velocity is v·Ω(s) and its angular
acceleration v²·Ω'(s) at constant speed, where, in T components,

    Ω = (−φ', −κ·sin φ, κ·cos φ),

κ the curvature (positive turning left), φ the cant angle (DEVELOPERS.md sign convention).
The position of the origin has r_c' = x_T and r_c'' = R·(Ω × e_x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from vehicle_fmu.track import TrackLine

__all__ = ["TrajectoryFrames", "cross", "skew", "trajectory_frames"]


@dataclass(frozen=True)
class TrajectoryFrames:
    """Frames at n arc lengths.

    Attributes
    ----------
    s
        Arc lengths [m], shape (n,).
    rotation
        T in G (columns x_T, y_T, z_T), shape (n, 3, 3).
    origin
        Position of the frame origin in G [m], shape (n, 3).
    omega, omega_rate
        Ω [1/m] and Ω' [1/m²] in T components, shape (n, 3).
    curvature, cant
        κ [1/m] and φ [rad], shape (n,).
    """

    s: NDArray
    rotation: NDArray
    origin: NDArray
    omega: NDArray
    omega_rate: NDArray
    curvature: NDArray
    cant: NDArray


def trajectory_frames(track: TrackLine, s: NDArray) -> TrajectoryFrames:
    """Evaluate the trajectory frames of a track at arc lengths ``s`` [m], shape (n,)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    points = track.points(s)
    omega, omega_rate = np.empty((len(s), 3)), np.empty((len(s), 3))
    _angular_rates(points.curvature, points.curvature_rate, points.cant, points.cant_rate,
                   points.cant_rate_rate, omega, omega_rate)
    return TrajectoryFrames(
        s=s,
        rotation=points.frame,
        origin=points.position,
        omega=omega,
        omega_rate=omega_rate,
        curvature=points.curvature,
        cant=points.cant,
    )


@njit(cache=True)
def _angular_rates(kappa, dkappa, phi, dphi, ddphi, omega, omega_rate):
    """Ω and Ω' from κ, κ', φ, φ', φ'' along s; on an offset track dφ/ds = φ_σ'/(1 − κe)
    varies with κ, which φ'' carries."""
    for i in range(kappa.shape[0]):
        sn, cs = np.sin(phi[i]), np.cos(phi[i])
        omega[i, 0] = -dphi[i]
        omega[i, 1] = -kappa[i] * sn
        omega[i, 2] = kappa[i] * cs
        omega_rate[i, 0] = -ddphi[i]
        omega_rate[i, 1] = -dkappa[i] * sn - kappa[i] * cs * dphi[i]
        omega_rate[i, 2] = dkappa[i] * cs - kappa[i] * sn * dphi[i]


def skew(v: NDArray) -> NDArray:
    """Cross-product matrices ṽ with ṽ·w = v × w, shape (..., 3, 3) for v of shape (..., 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def cross(a: NDArray, b: NDArray) -> NDArray:
    """Row-wise cross product a × b of arrays of shape (..., 3) (broadcasting)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1], axis=-1)
