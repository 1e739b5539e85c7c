"""Trajectory-frame kinematics against numerical differentiation of the track frames."""

from __future__ import annotations

import numpy as np

from vehicle_fmu.frames import skew, trajectory_frames
from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent


def _line(offset: float = 2.5):
    return Alignment(
        [Tangent(50.0), Clothoid(120.0, 0.0, 1 / 750, 0.0, 0.105), Arc(200.0, 1 / 750, 0.105)]
    ).track(offset)


def test_angular_rate_is_the_derivative_of_the_frame():
    """Ω̃ = Rᵀ·dR/ds: central differences (step 1e-3 m, error ~1e-9) inside the clothoid with
    cant and on the arc, on a track offset from the reference axis."""
    line = _line()
    s = np.array([80.0, 150.0, 300.0])
    ds = 1e-3
    fr = trajectory_frames(line, s)
    d_rot = (line.frame(s + ds) - line.frame(s - ds)) / (2 * ds)
    numeric = np.einsum("nji,njk->nik", fr.rotation, d_rot)
    np.testing.assert_allclose(numeric, skew(fr.omega), atol=1e-8)


def test_angular_acceleration_and_origin_curvature():
    """Ω' by differences of Ω (clothoid: curvature and cant rates non-zero), and
    r_c'' = R·(Ω × e_x) by second differences of the position (step 0.05 m) of the reference
    axis (an offset track's s ↔ σ table is piecewise linear, which spoils second differences)."""
    line = _line()
    s = np.array([90.0, 140.0])
    ds = 0.05
    fr = trajectory_frames(line, s)
    om_num = (trajectory_frames(line, s + ds).omega - trajectory_frames(line, s - ds).omega) / (
        2 * ds
    )
    np.testing.assert_allclose(fr.omega_rate, om_num, atol=1e-9)
    line = _line(0.0)
    fr = trajectory_frames(line, s)
    pos = (line.position(s + ds) - 2 * line.position(s) + line.position(s - ds)) / ds**2
    expected = np.einsum("nij,nj->ni", fr.rotation, np.cross(fr.omega, [1.0, 0.0, 0.0]))
    np.testing.assert_allclose(pos, expected, atol=2e-7)
