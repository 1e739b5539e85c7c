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

A zero-length element sheared by δ applies P at a and −P at b, points δ apart: a net couple
δ × P that no external load balances (a real spring carries it as end moments). Each body
therefore also receives half of the opposite couple, ½·P × δ (in its own axes, R_fiᵀ·½P̃·δ),
so that the suspension's forces are in moment equilibrium and the supported weight's shift
reaches the wheels (12.5 kN·m on the whole vehicle for its secondary springs sheared by 30 mm
in steady curving at 120 km/h on R = 750 m). The split between the two bodies is that of a
spring with equal end fixity; the whole vehicle's loads on the rails do not depend on it,
single wheel loads by up to about 1 kN. Its reciprocal makes the pair conservative: the
preload turns with the element's mean rotation θ̄ = ½(R_fa·θ_a + R_fb·θ_b), F = P + θ̄ × P − …,
which adds Lᵀ·P̃·Θ (Θ the map to θ̄) to K, the transpose of the couple's −Θᵀ·P̃·L, so that
the suspension's stiffness stays symmetric (as it is without preload on straight track).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from vehicle_fmu.frames import TrajectoryFrames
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
    n = 6 * layout.n_bodies
    stiffness, damping, force = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    _assemble(
        np.asarray(layout.spring_bodies, dtype=np.int64).reshape(-1, 3),
        np.asarray(layout.spring_points, dtype=float).reshape(-1, 2, 3), layout.height,
        np.asarray(layout.spring_stiffness, dtype=float).reshape(-1, 3),
        np.asarray(layout.spring_damping, dtype=float).reshape(-1, 3),
        np.asarray(layout.spring_preload, dtype=float).reshape(-1, 3),
        np.asarray(layout.rot_bodies, dtype=np.int64).reshape(-1, 2),
        np.asarray(layout.rot_axis, dtype=np.int64), np.asarray(layout.rot_stiffness, float),
        layout.guide_stiffness.reshape(-1), layout.guide_damping.reshape(-1),
        frames.rotation, frames.origin, frames_ahead.rotation, frames_ahead.origin,
        frames_behind.rotation, frames_behind.origin, float(speed), float(ds),
        stiffness, damping, force)
    return SuspensionForces(stiffness=stiffness, damping=damping, force=force)


@njit(cache=True)
def _relative(rot, f, a):
    """R_fa = R_fᵀ·R_a, the rotation from the frame of body a to that of body f."""
    out = np.empty((3, 3))
    for i in range(3):
        for k in range(3):
            out[i, k] = rot[f, 0, i] * rot[a, 0, k] + rot[f, 1, i] * rot[a, 1, k] \
                + rot[f, 2, i] * rot[a, 2, k]
    return out


@njit(cache=True)
def _deformation(a, b, f, point_a, point_b, height, rot, origin):
    """c = R_fᵀ(r_a − r_b) + R_fa·(h_a e_z + a_a) − R_fb·(h_b e_z + a_b), shape (3,)."""
    r_fa, r_fb = _relative(rot, f, a), _relative(rot, f, b)
    arm_a, arm_b = point_a.copy(), point_b.copy()
    arm_a[2] += height[a]
    arm_b[2] += height[b]
    c = np.empty(3)
    for i in range(3):
        c[i] = (rot[f, 0, i] * (origin[a, 0] - origin[b, 0])
                + rot[f, 1, i] * (origin[a, 1] - origin[b, 1])
                + rot[f, 2, i] * (origin[a, 2] - origin[b, 2]))
        c[i] += r_fa[i, 0] * arm_a[0] + r_fa[i, 1] * arm_a[1] + r_fa[i, 2] * arm_a[2]
        c[i] -= r_fb[i, 0] * arm_b[0] + r_fb[i, 1] * arm_b[1] + r_fb[i, 2] * arm_b[2]
    return c


@njit(cache=True)
def _times_skew(m, v):
    """M·ṽ for a 3 × 3 matrix M (ṽ·w = v × w)."""
    out = np.empty((3, 3))
    for i in range(3):
        out[i, 0] = m[i, 1] * v[2] - m[i, 2] * v[1]
        out[i, 1] = m[i, 2] * v[0] - m[i, 0] * v[2]
        out[i, 2] = m[i, 0] * v[1] - m[i, 1] * v[0]
    return out


@njit(cache=True)
def _assemble(bodies, points, height, k_e, c_e, preload, rot_bodies, rot_axis, k_rot,
              guide_k, guide_c, rot, origin, rot_ahead, origin_ahead, rot_behind,
              origin_behind, speed, ds, stiffness, damping, force):
    """Kernel of :func:`suspension_forces`: per element the 3 × 12 map L = [G_a | −G_b] on
    the slots of a and b adds Lᵀ·diag(k)·L, Lᵀ·diag(c)·L and Lᵀ·f_e, then the geometric
    stiffness of the preload, the rotational springs and the guides."""
    local = np.empty((3, 12))
    cols = np.empty(12, dtype=np.int64)
    for e in range(bodies.shape[0]):
        a, b, f = bodies[e, 0], bodies[e, 1], bodies[e, 2]
        pa, pb = points[e, 0], points[e, 1]
        c = _deformation(a, b, f, pa, pb, height, rot, origin)
        c_rate = speed * (_deformation(a, b, f, pa, pb, height, rot_ahead, origin_ahead)
                          - _deformation(a, b, f, pa, pb, height, rot_behind, origin_behind)
                          ) / (2 * ds)
        r_fa, r_fb = _relative(rot, f, a), _relative(rot, f, b)
        arm_a, arm_b = _times_skew(r_fa, pa), _times_skew(r_fb, pb)
        for i in range(3):
            for j in range(3):
                local[i, j], local[i, 3 + j] = r_fa[i, j], -arm_a[i, j]
                local[i, 6 + j], local[i, 9 + j] = -r_fb[i, j], arm_b[i, j]
        for j in range(6):
            cols[j], cols[6 + j] = 6 * a + j, 6 * b + j
        f_e = preload[e] - k_e[e] * c - c_e[e] * c_rate
        for p in range(12):
            for q in range(12):
                k_pq, c_pq = 0.0, 0.0
                for i in range(3):
                    k_pq += local[i, p] * k_e[e, i] * local[i, q]
                    c_pq += local[i, p] * c_e[e, i] * local[i, q]
                stiffness[cols[p], cols[q]] += k_pq
                damping[cols[p], cols[q]] += c_pq
            for i in range(3):
                force[cols[p]] += local[i, p] * f_e[i]
        # geometric stiffness of the preload P at rotating attachment points: −P̃_a·ã_a on
        # body a (P_a = R_faᵀP), +P̃_b·ã_b on body b
        _add_geometric_stiffness(stiffness, a, r_fa, pa, preload[e], -1.0)
        _add_geometric_stiffness(stiffness, b, r_fb, pb, preload[e], 1.0)
        # the couple of the sheared element, ½·P̃·δ on each body, and its reciprocal
        _add_shear_couple(stiffness, force, r_fa, r_fb, local, cols, c, preload[e])
    for r in range(rot_bodies.shape[0]):
        a, b = rot_bodies[r, 0], rot_bodies[r, 1]
        rel = _relative(rot, b, a)
        axis = rot_axis[r] - 3
        vee = 0.5 * (rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1])[axis]
        ia, ib = 6 * a + rot_axis[r], 6 * b + rot_axis[r]
        stiffness[ia, ia] += k_rot[r]
        stiffness[ib, ib] += k_rot[r]
        stiffness[ia, ib] -= k_rot[r]
        stiffness[ib, ia] -= k_rot[r]
        force[ia] -= k_rot[r] * vee
        force[ib] += k_rot[r] * vee
    for i in range(guide_k.shape[0]):
        stiffness[i, i] += guide_k[i]
        damping[i, i] += guide_c[i]


@njit(cache=True)
def _add_geometric_stiffness(stiffness, body, r_f, point, preload, sign):
    """Add sign·P̃_i·ã_i, P_i = R_fiᵀP, to the rotation block of ``body``."""
    load = np.empty(3)
    for j in range(3):
        load[j] = r_f[0, j] * preload[0] + r_f[1, j] * preload[1] + r_f[2, j] * preload[2]
    geo = _times_skew(_skew(load), point)
    for i in range(3):
        for j in range(3):
            stiffness[6 * body + 3 + i, 6 * body + 3 + j] += sign * geo[i, j]


@njit(cache=True)
def _add_shear_couple(stiffness, force, r_fa, r_fb, local, cols, c, preload):
    """Add an element's shear couple and its reciprocal on the slots ``cols`` (map ``local``
    L (3, 12), offset ``c`` and preload P in the element's axes f, R_fa and R_fb the
    rotations to them from its bodies' axes). With Θ = ½[0 | R_fa | 0 | R_fb] (the map to
    the mean rotation θ̄) and A = Θᵀ·P̃·L: the couple ½R_fiᵀP̃·(L·q + c) on each body's
    rotations adds Θᵀ·P̃·c to f and −A to K, the preload turned by θ̄ (θ̄ × P through L)
    −Aᵀ to K (Q = f − K·q), so that K stays symmetric."""
    half = _skew(preload) * 0.5
    turn = np.zeros((12, 3))  # Θᵀ·P̃: rows of a's and b's rotation slots
    for j in range(3):
        for i in range(3):
            for m in range(3):
                turn[3 + j, i] += r_fa[m, j] * half[m, i]
                turn[9 + j, i] += r_fb[m, j] * half[m, i]
    for p in range(12):
        force[cols[p]] += turn[p, 0] * c[0] + turn[p, 1] * c[1] + turn[p, 2] * c[2]
    for p in range(12):
        for q in range(12):
            a_pq = turn[p, 0] * local[0, q] + turn[p, 1] * local[1, q] + turn[p, 2] * local[2, q]
            if a_pq != 0.0:
                stiffness[cols[p], cols[q]] -= a_pq
                stiffness[cols[q], cols[p]] -= a_pq


@njit(cache=True)
def _skew(v):
    out = np.zeros((3, 3))
    out[0, 1], out[0, 2] = -v[2], v[1]
    out[1, 0], out[1, 2] = v[2], -v[0]
    out[2, 0], out[2, 1] = -v[1], v[0]
    return out
