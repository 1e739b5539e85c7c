"""Track alignment geometry against closed forms (circle, offset line, frames)."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent


def test_circle_positions_match_closed_form():
    """A left arc of radius R starting northward from the origin: centre at (−R, 0)."""
    R, L = 750.0, 207.0
    al = Alignment.circular(R, L)
    sigma = np.linspace(0.0, L, 11)
    pos = al.position(sigma)
    theta = sigma / R
    expected = np.column_stack([-R + R * np.cos(theta), R * np.sin(theta)])
    np.testing.assert_allclose(pos, expected, atol=1e-9)
    np.testing.assert_allclose(al.azimuth(sigma), -theta, atol=1e-12)


def test_position_derivative_is_unit_tangent_through_clothoids():
    """dP/dσ equals (sin ψ, cos ψ) by central differences on a full transition layout."""
    al = Alignment(
        [Tangent(50.0), Clothoid(80.0, 0.0, 1 / 750, 0.0, 0.105), Arc(207.0, 1 / 750, 0.105),
         Clothoid(80.0, 1 / 750, 0.0, 0.105, 0.0), Tangent(50.0)],
        azimuth0=0.3,
    )
    sigma = np.linspace(1.0, al.length - 1.0, 97)
    h = 1e-3
    dp = (al.position(sigma + h) - al.position(sigma - h)) / (2 * h)
    np.testing.assert_allclose(dp, al.tangent(sigma), atol=1e-8)
    # the heading change over the whole layout equals −∫κ dσ
    turn = 0.5 * 80 / 750 * 2 + 207 / 750
    assert al.azimuth(al.length) == pytest.approx(0.3 - turn, abs=1e-12)
    assert al.cant(130.0 + 100.0) == pytest.approx(0.105)
    assert al.cant(50.0 + 40.0) == pytest.approx(0.0525)


def test_offset_track_length_and_curvature():
    """A track 2.5 m to the left of a left arc has radius R − e and length (1 − e/R)·L."""
    R, L, e = 750.0, 207.0, 2.5
    tr = Alignment.circular(R, L).track(e)
    assert tr.length == pytest.approx(L * (1 - e / R), rel=1e-12)
    assert tr.curvature(10.0) == pytest.approx(1 / (R - e), rel=1e-12)
    s = np.linspace(-5.0, tr.length + 5.0, 23)
    np.testing.assert_allclose(tr.s(tr.sigma(s)), s, atol=1e-9)
    # the centre line stays at distance R − e from the circle centre
    p = tr.position(np.linspace(0, tr.length, 9))
    np.testing.assert_allclose(np.hypot(p[:, 0] + R, p[:, 1]), R - e, atol=1e-9)


def test_canted_frame_is_orthonormal_and_tilts_towards_the_centre():
    """T is right-handed; with positive cant its normal leans left (towards a left curve)."""
    tr = Alignment.circular(750.0, 207.0, cant=0.105).track(0.0)
    f = tr.frame(np.array([0.0, 100.0]))
    for m in f:
        np.testing.assert_allclose(m.T @ m, np.eye(3), atol=1e-12)
        assert np.linalg.det(m) == pytest.approx(1.0)
    h = tr.horizontal_frame(np.array([0.0]))[0]
    z_t = f[0][:, 2]
    assert z_t @ h[:, 1] == pytest.approx(np.sin(0.105))
    assert z_t @ h[:, 2] == pytest.approx(np.cos(0.105))


def test_bad_segments_are_refused():
    with pytest.raises(ValueError, match="length"):
        Tangent(-1.0)
    with pytest.raises(ValueError, match="cant"):
        Arc(10.0, 0.0, cant=1.0)


def test_circular_through_has_the_given_heading_at_the_given_point():
    """Heading ψ at σ = a: ψ0 = ψ + a/R for a left curve (dψ/dσ = −1/R); straight: ψ0 = ψ."""
    al = Alignment.circular_through(750.0, 500.0, azimuth=0.138, at=120.0)
    assert al.azimuth(120.0) == pytest.approx(0.138, abs=1e-12)
    assert al.azimuth0 == pytest.approx(0.138 + 120.0 / 750.0, abs=1e-12)
    straight = Alignment.circular_through(np.inf, 500.0, azimuth=0.3, at=120.0)
    assert straight.azimuth(0.0) == pytest.approx(0.3)
