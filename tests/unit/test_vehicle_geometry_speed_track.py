"""The one-lookup track evaluation (`TrackLine.points`) and the trajectory frames built on it,
against the separate `TrackLine` methods and the closed form of a circular arc."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.frames import trajectory_frames
from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent

RADIUS, CANT = 750.0, 0.105


def _mixed(offset: float):
    """Tangent, clothoids and arcs of both senses, with cant, away from the origin."""
    return Alignment(
        [Tangent(50.0), Clothoid(80.0, 0.0, 1 / RADIUS, 0.0, CANT), Arc(150.0, 1 / RADIUS, CANT),
         Clothoid(60.0, 1 / RADIUS, -1 / 500, CANT, -0.05), Arc(100.0, -1 / 500, -0.05)],
        azimuth0=1.0, origin=(3.0e3, -4.0e3),
    ).track(offset)


def _beyond_both_ends(line) -> np.ndarray:
    """Arc lengths over the whole line, 30 m beyond both ends, and the ends themselves."""
    return np.concatenate([np.linspace(-30.0, line.length + 30.0, 1501), [0.0, line.length]])


@pytest.mark.parametrize("offset", [0.0, 2.5, -2.5])
def test_points_equal_the_separate_methods(offset):
    """One σ(s) lookup for all quantities gives what the separate methods give: the same
    formulas evaluated once, so curvature, cant, its rate and the frame agree to a few ulp
    (1e-15 relative), and the positions (the same 12-point quadrature summed in NumPy's
    order, coordinates of 5 km) to 1e-12 m, a hundred times their round-off."""
    line = _mixed(offset)
    s = _beyond_both_ends(line)
    points = line.points(s)
    sigma = line.sigma(s)
    scale = 1.0 - line.alignment.curvature(sigma) * offset
    np.testing.assert_allclose(points.curvature, line.curvature(s), rtol=1e-15, atol=1e-19)
    np.testing.assert_allclose(points.cant, line.cant(s), rtol=1e-15, atol=1e-19)
    np.testing.assert_allclose(points.cant_rate, line.cant_rate(s), rtol=1e-15, atol=1e-21)
    np.testing.assert_allclose(points.curvature_rate,
                               line.alignment.curvature_rate(sigma) / scale**3,
                               rtol=1e-15, atol=1e-22)
    np.testing.assert_allclose(points.cant_rate_rate,
                               points.cant_rate * scale * offset * points.curvature_rate,
                               rtol=1e-15, atol=1e-25)
    np.testing.assert_allclose(points.frame, line.frame(s), rtol=0, atol=1e-15)
    np.testing.assert_allclose(points.position, line.position(s), rtol=0, atol=1e-12)


@pytest.mark.parametrize("offset", [0.0, 2.0, -2.0])
def test_points_on_a_circular_arc_are_the_closed_form(offset):
    """On an arc of radius R turning left, the track at offset e is the circle of radius
    R − e about the centre of curvature: its point at s has heading ψ = ψ0 − s/(R − e), lies
    at C − (R − e)·n(ψ) with the left normal n = (−cos ψ, sin ψ), and its frame is T(0)
    rotated about the vertical by s·κ_t, κ_t = 1/(R − e). Off the reference axis σ(s) comes
    from the cumulative s(σ) table (2000 sums of 0.5 m over 1 km), exact up to its
    accumulated round-off, 2000·1.1e-16·1000 m ≈ 2e-10 m at worst: positions to 5e-10 m and
    frame entries to 1e-12 (2e-10 m / 750 m of heading, with margin); the 12-point rule
    itself is exact to ~1e-20 m."""
    psi0 = 0.4
    line = Alignment.circular(RADIUS, 1000.0, cant=CANT, azimuth0=psi0).track(offset)
    s = np.linspace(0.0, line.length, 401)
    points = line.points(s)
    radius = RADIUS - offset
    centre = RADIUS * np.array([-np.cos(psi0), np.sin(psi0)])
    psi = psi0 - s / radius
    xy = centre - radius * np.column_stack([-np.cos(psi), np.sin(psi)])
    np.testing.assert_allclose(points.position[:, :2], xy, rtol=0, atol=5e-10)
    np.testing.assert_array_equal(points.position[:, 2], 0.0)
    angle = s / radius
    c, sn = np.cos(angle), np.sin(angle)
    about_vertical = np.zeros((len(s), 3, 3))
    about_vertical[:, 0, 0], about_vertical[:, 0, 1] = c, -sn
    about_vertical[:, 1, 0], about_vertical[:, 1, 1] = sn, c
    about_vertical[:, 2, 2] = 1.0
    np.testing.assert_allclose(points.frame, about_vertical @ points.frame[0], rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(points.curvature, 1.0 / radius, rtol=1e-15)
    np.testing.assert_array_equal(points.cant, CANT)
    np.testing.assert_array_equal(points.curvature_rate, 0.0)
    np.testing.assert_array_equal(points.cant_rate, 0.0)


def _frames_by_separate_methods(line, s):
    """Trajectory-frame quantities from the separate TrackLine methods (frames.py's module
    docstring: Ω = (−φ', −κ sin φ, κ cos φ) and its derivative along s)."""
    kappa, phi, dphi = line.curvature(s), line.cant(s), line.cant_rate(s)
    sigma = line.sigma(s)
    scale = 1.0 - line.alignment.curvature(sigma) * line.offset
    dkappa = line.alignment.curvature_rate(sigma) / scale**3
    ddphi = dphi * scale * line.offset * dkappa
    sn, cs = np.sin(phi), np.cos(phi)
    omega = np.column_stack([-dphi, -kappa * sn, kappa * cs])
    omega_rate = np.column_stack([-ddphi, -dkappa * sn - kappa * cs * dphi,
                                  dkappa * cs - kappa * sn * dphi])
    return line.frame(s), line.position(s), omega, omega_rate, kappa, phi


def test_trajectory_frames_equal_the_general_track_lookup():
    """Trajectory frames on an offset line with clothoids (where every term of Ω' is
    non-zero) equal those assembled from the separate methods: same formulas, so 1e-15
    relative to the largest component (positions 1e-12 m, as above)."""
    line = _mixed(-2.5)
    s = _beyond_both_ends(line)
    frames = trajectory_frames(line, s)
    rotation, origin, omega, omega_rate, kappa, phi = _frames_by_separate_methods(line, s)
    np.testing.assert_array_equal(frames.s, s)
    np.testing.assert_allclose(frames.rotation, rotation, rtol=0, atol=1e-15)
    np.testing.assert_allclose(frames.origin, origin, rtol=0, atol=1e-12)
    for fast, general in ((frames.omega, omega), (frames.omega_rate, omega_rate),
                          (frames.curvature, kappa), (frames.cant, phi)):
        np.testing.assert_allclose(fast, general, rtol=0, atol=1e-15 * np.abs(general).max())


def test_uniform_track_is_one_tangent_or_arc_around_the_points():
    """`TrackLine.uniform_around`: true for an interval on one arc or one tangent (where the
    trajectory frames at all its points see one curvature and cant, to the bit, and no cant
    rate), false as soon as the interval, widened by the margin, reaches a clothoid."""
    line = _mixed(2.0)
    inside = np.linspace(140.0, 270.0, 7)
    assert line.uniform_around(inside, 0.05)
    frames = trajectory_frames(line, np.concatenate([inside - 0.05, inside, inside + 0.05]))
    assert np.ptp(frames.curvature) == 0.0 and np.ptp(frames.cant) == 0.0
    np.testing.assert_array_equal(frames.omega[:, 0], 0.0)
    assert line.uniform_around(np.linspace(-20.0, 49.0, 7), 0.05)
    assert line.uniform_around([line.length - 10.0, line.length + 20.0], 0.05)
    sigma_end = 280.0  # the arc ends at σ = 280 m
    s_end = float(line.s(sigma_end))
    assert not line.uniform_around([150.0, s_end - 0.01], 0.05)
    assert line.uniform_around([150.0, s_end - 0.1], 0.05)
    assert not line.uniform_around(np.linspace(30.0, 60.0, 7), 0.05)
