"""The compiled suspension assembly against a dense element-by-element assembly of the
formulas of `vehicle_fmu.suspension` (its module docstring)."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.frames import trajectory_frames
from vehicle_fmu.layout import free_wheelset_layout, vehicle_layout
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.suspension import suspension_forces
from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent

SPEED, DS = 33.33, 0.05


def _tilde(v: np.ndarray) -> np.ndarray:
    """ṽ with ṽ·w = v × w, column j = v × e_j."""
    return np.stack([np.cross(v, e) for e in np.eye(3)], axis=1)


def _deformation(layout, frames, e: int) -> np.ndarray:
    a, b, f = layout.spring_bodies[e]
    rot, origin = frames.rotation, frames.origin
    arm_a = layout.spring_points[e, 0] + [0.0, 0.0, layout.height[a]]
    arm_b = layout.spring_points[e, 1] + [0.0, 0.0, layout.height[b]]
    return (rot[f].T @ (origin[a] - origin[b]) + rot[f].T @ rot[a] @ arm_a
            - rot[f].T @ rot[b] @ arm_b)


def _dense(layout, frames, ahead, behind):
    """δ = G_a·q_a − G_b·q_b + c with G_i = R_fi·[E | −ã_i]; K = Σ Bᵀ·diag(k)·B,
    C = Σ Bᵀ·diag(c)·B, f = Σ Bᵀ(P − k·c − c_d·ċ) with ċ = v·(c(s + ds) − c(s − ds))/(2ds);
    geometric stiffness −P̃_a·ã_a and +P̃_b·ã_b (P_i = R_fiᵀP) on the rotations; the couple
    ½·P × δ of the sheared element on the rotations of each of its bodies (R_fiᵀ·½P̃·δ) and
    its reciprocal, the preload turned by the mean rotation ½(R_fa·θ_a + R_fb·θ_b);
    rotational springs on the relative frame rotation; guides on the diagonal."""
    n = 6 * layout.n_bodies
    stiffness, damping, force = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    rot = frames.rotation
    for e, (a, b, f) in enumerate(layout.spring_bodies):
        pa, pb = layout.spring_points[e]
        r_fa, r_fb = rot[f].T @ rot[a], rot[f].T @ rot[b]
        big = np.zeros((3, n))
        big[:, 6 * a:6 * a + 6] += np.hstack([r_fa, -r_fa @ _tilde(pa)])
        big[:, 6 * b:6 * b + 6] -= np.hstack([r_fb, -r_fb @ _tilde(pb)])
        k, c_d, pre = (layout.spring_stiffness[e], layout.spring_damping[e],
                       layout.spring_preload[e])
        c = _deformation(layout, frames, e)
        c_rate = SPEED * (_deformation(layout, ahead, e) - _deformation(layout, behind, e)) / (
            2 * DS)
        stiffness += big.T @ (k[:, None] * big)
        damping += big.T @ (c_d[:, None] * big)
        force += big.T @ (pre - k * c - c_d * c_rate)
        stiffness[6 * a + 3:6 * a + 6, 6 * a + 3:6 * a + 6] -= _tilde(r_fa.T @ pre) @ _tilde(pa)
        stiffness[6 * b + 3:6 * b + 6, 6 * b + 3:6 * b + 6] += _tilde(r_fb.T @ pre) @ _tilde(pb)
        for body, r_f in ((a, r_fa), (b, r_fb)):  # moment r_fᵀ·½(P × δ), δ = big·q + c
            half_turn = 0.5 * r_f.T @ _tilde(pre)
            stiffness[6 * body + 3:6 * body + 6] -= half_turn @ big
            force[6 * body + 3:6 * body + 6] += half_turn @ c
        mean_rotation = np.zeros((3, n))  # θ̄ = ½(R_fa·θ_a + R_fb·θ_b)
        mean_rotation[:, 6 * a + 3:6 * a + 6] += 0.5 * r_fa
        mean_rotation[:, 6 * b + 3:6 * b + 6] += 0.5 * r_fb
        stiffness += big.T @ _tilde(pre) @ mean_rotation  # force θ̄ × P = −P̃·θ̄ through big
    for (a, b), axis, k in zip(layout.rot_bodies, layout.rot_axis, layout.rot_stiffness,
                               strict=True):
        rel = rot[b].T @ rot[a]
        theta = 0.5 * np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0],
                                rel[1, 0] - rel[0, 1]])[axis - 3]
        ia, ib = 6 * a + axis, 6 * b + axis
        stiffness[[ia, ib, ia, ib], [ia, ib, ib, ia]] += [k, k, -k, -k]
        force[ia] -= k * theta
        force[ib] += k * theta
    stiffness[np.diag_indices(n)] += layout.guide_stiffness.reshape(-1)
    damping[np.diag_indices(n)] += layout.guide_damping.reshape(-1)
    return stiffness, damping, force


@pytest.mark.parametrize("kind", ["vehicle", "free wheelset"])
def test_suspension_equals_the_dense_assembly(kind):
    """On a canted clothoid between a tangent and an arc, offset 2 m from a reference axis
    1 km from the origin, with the car body straddling the clothoid's start, then in it:
    K and C agree to 1e-14 of their largest entry (sums of up to 36 products in another
    order), f to 1e-12 of its largest (1e5 N preloads times arms of up to 9 m cancel between
    elements, and the deformation rate is a difference quotient, v/(2·ds) = 333 /s, of
    geometric deformations computed from 10-m differences)."""
    params = VehicleParameters.load("pioneer")
    layout = vehicle_layout(params, 9.81) if kind == "vehicle" else free_wheelset_layout(params)
    line = Alignment([Tangent(50.0), Clothoid(80.0, 0.0, 1 / 750, 0.0, 0.105),
                      Arc(300.0, 1 / 750, 0.105)], azimuth0=0.5, origin=(1e3, 2e3)).track(2.0)
    for front in (60.0, 110.0, 160.0):
        s = front - layout.offset
        frames, ahead, behind = (trajectory_frames(line, s + d) for d in (0.0, DS, -DS))
        susp = suspension_forces(layout, frames, ahead, behind, SPEED, DS)
        stiffness, damping, force = _dense(layout, frames, ahead, behind)
        for got, want, rel in ((susp.stiffness, stiffness, 1e-14),
                               (susp.damping, damping, 1e-14), (susp.force, force, 1e-12)):
            np.testing.assert_allclose(got, want, rtol=0, atol=rel * np.abs(want).max())


def test_the_preloaded_suspension_is_conservative_on_straight_track():
    """On straight level track the suspension's stiffness over the 38 DOF is symmetric to
    round-off: the sheared elements' couples ½·P × δ on the rotations come with their
    reciprocal, the preload turned by the elements' mean rotation, on the translations (the
    couple alone had left one-sided entries of up to 936 kN·m/rad, a circulatory force)."""
    params = VehicleParameters.load("pioneer")
    layout = vehicle_layout(params, 9.81)
    line = Alignment.circular(np.inf, 3000.0).track(0.0)
    frames = trajectory_frames(line, 500.0 - layout.offset)
    stiffness = suspension_forces(layout, frames, frames, frames, SPEED, DS).stiffness
    k = stiffness[np.ix_(layout.dof, layout.dof)]
    np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-9 * np.abs(k).max())
