"""Linear suspension forces between bodies that ride in different trajectory frames.

For an element between bodies a and b with axes of the trajectory frame of body f, the
deformation in f components is

    δ = G_a·q_a − G_b·q_b + c(s),    G_i = R_fi·[E | −ã_i],
    c = R_fᵀ(r_a − r_b) + R_fa·(h_a e_z + a_a) − R_fb·(h_b e_z + a_b),

with R_fi = R_fᵀR_i the rotation between the frames, r_i their origins, h_i the body heights
and a_i the attachment points (small body rotations θ_i, linearised). c vanishes on straight
track and carries the curve's geometric offsets (versines, relative yaw, cant twist). The force
on body a is F = P − K·δ − C·δ̇ (P the static preload), on body b −F; their generalised forces
are G_aᵀF and −G_bᵀF (virtual work). The preload acting at rotating attachment points adds the
geometric stiffness −P̃·ã to the rotations (the destabilising moment of the supported weight).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.frames import TrajectoryFrames, skew
from vehicle_fmu.layout import Layout

__all__ = ["SuspensionForces", "suspension_forces"]


@dataclass(frozen=True)
class SuspensionForces:
    """Affine suspension force Q = f − K·q − C·q̇ over the 6·nb body slots.

    Attributes
    ----------
    stiffness, damping
        K and C, shape (6nb, 6nb).
    force
        f [N, N·m], shape (6nb,).
    """

    stiffness: NDArray
    damping: NDArray
    force: NDArray


def _offsets(layout: Layout, frames: TrajectoryFrames) -> tuple[NDArray, NDArray, NDArray]:
    """Element maps G_a, G_b (ne, 3, 6) and geometric deformations c (ne, 3)."""
    a, b, f = layout.spring_bodies.T
    rot = frames.rotation
    r_fa = np.einsum("eji,ejk->eik", rot[f], rot[a])
    r_fb = np.einsum("eji,ejk->eik", rot[f], rot[b])
    pa, pb = layout.spring_points[:, 0], layout.spring_points[:, 1]
    g_a = np.concatenate([r_fa, -r_fa @ skew(pa)], axis=2)
    g_b = np.concatenate([r_fb, -r_fb @ skew(pb)], axis=2)
    ez = np.array([0.0, 0.0, 1.0])
    arm_a = pa + layout.height[a, None] * ez
    arm_b = pb + layout.height[b, None] * ez
    c = (
        np.einsum("eji,ej->ei", rot[f], frames.origin[a] - frames.origin[b])
        + np.einsum("eij,ej->ei", r_fa, arm_a)
        - np.einsum("eij,ej->ei", r_fb, arm_b)
    )
    return g_a, g_b, c


def _relative_rotation(layout: Layout, frames: TrajectoryFrames) -> NDArray:
    """Small rotation of the frame of a relative to that of b about each spring's axis."""
    a, b = layout.rot_bodies.T
    rel = np.einsum("rji,rjk->rik", frames.rotation[b], frames.rotation[a])
    vee = 0.5 * np.stack(
        [rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]],
        axis=1,
    )
    return vee[np.arange(len(a)), layout.rot_axis - 3]


def suspension_forces(
    layout: Layout,
    frames: TrajectoryFrames,
    frames_ahead: TrajectoryFrames,
    frames_behind: TrajectoryFrames,
    speed: float,
    ds: float,
) -> SuspensionForces:
    """Assemble the suspension's K, C and f at one instant.

    Parameters
    ----------
    layout
        The vehicle topology.
    frames, frames_ahead, frames_behind
        Trajectory frames of the bodies at s_i, s_i + ds and s_i − ds.
    speed
        v [m/s]; the geometric deformation rate is ċ = v·dc/ds (central difference).
    ds
        Arc-length step of the difference [m].
    """
    nb = layout.n_bodies
    n = 6 * nb
    stiffness = np.zeros((n, n))
    damping = np.zeros((n, n))
    force = np.zeros(n)
    a, b, _ = layout.spring_bodies.T
    ne = len(a)
    if ne:
        g_a, g_b, c = _offsets(layout, frames)
        c_rate = speed * (_offsets(layout, frames_ahead)[2]
                          - _offsets(layout, frames_behind)[2]) / (2 * ds)
        big = np.zeros((ne, 3, nb, 6))
        big[np.arange(ne), :, a, :] += g_a
        big[np.arange(ne), :, b, :] -= g_b
        big = big.reshape(ne, 3, n)
        k_e, c_e = layout.spring_stiffness, layout.spring_damping
        flat = big.reshape(3 * ne, n)
        stiffness += flat.T @ (k_e.reshape(-1, 1) * flat)
        damping += flat.T @ (c_e.reshape(-1, 1) * flat)
        f_e = layout.spring_preload - k_e * c - c_e * c_rate
        force += np.einsum("eiq,ei->q", big, f_e)
        # geometric stiffness of the preload at rotating attachment points
        pre_a = np.einsum("eji,ej->ei", g_a[:, :, :3], layout.spring_preload)
        pre_b = np.einsum("eji,ej->ei", g_b[:, :, :3], layout.spring_preload)
        geo_a = -skew(pre_a) @ skew(layout.spring_points[:, 0])
        geo_b = skew(pre_b) @ skew(layout.spring_points[:, 1])
        for e in range(ne):
            ra, rb = 6 * a[e] + 3, 6 * b[e] + 3
            stiffness[ra:ra + 3, ra:ra + 3] += geo_a[e]
            stiffness[rb:rb + 3, rb:rb + 3] += geo_b[e]
    if len(layout.rot_axis):
        theta0 = _relative_rotation(layout, frames)
        ia = 6 * layout.rot_bodies[:, 0] + layout.rot_axis
        ib = 6 * layout.rot_bodies[:, 1] + layout.rot_axis
        k_r = layout.rot_stiffness
        np.add.at(stiffness, (ia, ia), k_r)
        np.add.at(stiffness, (ib, ib), k_r)
        np.add.at(stiffness, (ia, ib), -k_r)
        np.add.at(stiffness, (ib, ia), -k_r)
        np.add.at(force, ia, -k_r * theta0)
        np.add.at(force, ib, k_r * theta0)
    slots = np.arange(n)
    stiffness[slots, slots] += layout.guide_stiffness.reshape(-1)
    damping[slots, slots] += layout.guide_damping.reshape(-1)
    return SuspensionForces(stiffness=stiffness, damping=damping, force=force)
