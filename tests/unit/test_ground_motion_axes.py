"""Projection of ground acceleration onto the axes of a line at azimuth ψ: rotation invariants."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.ground_motion.axes import bridge_axes_matrix, from_bridge_axes, to_bridge_axes

RNG = np.random.default_rng(7)
ACC = RNG.standard_normal((50, 3))
AZIMUTHS = [0.0, 0.3, np.pi / 2, 2.0, np.pi, 4.4, 2 * np.pi - 0.1]


@pytest.mark.parametrize("psi", AZIMUTHS)
def test_map_is_a_proper_rotation_about_the_vertical(psi):
    """R is orthogonal with det +1 (no reflection) and leaves the vertical unchanged;
    round-off tolerance 1e-12."""
    r = bridge_axes_matrix(psi)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    out = to_bridge_axes(ACC, psi)
    np.testing.assert_allclose(out[:, 2], ACC[:, 2], atol=1e-12)
    np.testing.assert_allclose(
        np.hypot(out[:, 0], out[:, 1]), np.hypot(ACC[:, 0], ACC[:, 1]), atol=1e-12
    )
    np.testing.assert_allclose(from_bridge_axes(out, psi), ACC, atol=1e-12)


def test_cardinal_headings():
    """Heading North (ψ = 0): longitudinal = North, left = West. Heading East (ψ = π/2):
    longitudinal = East, left = North. Exact up to round-off of sin/cos (1e-15)."""
    east, north, up = 1.0, 2.0, 3.0
    a = np.array([east, north, up])
    np.testing.assert_allclose(to_bridge_axes(a, 0.0), [north, -east, up], atol=1e-15)
    np.testing.assert_allclose(to_bridge_axes(a, np.pi / 2), [east, north, up], atol=1e-15)


@pytest.mark.parametrize("psi", AZIMUTHS)
def test_reversing_the_heading_flips_both_horizontal_axes(psi):
    """ψ + π reverses the direction of travel: longitudinal and left both change sign."""
    np.testing.assert_allclose(
        to_bridge_axes(ACC, psi + np.pi),
        to_bridge_axes(ACC, psi) * [-1.0, -1.0, 1.0],
        atol=1e-12,
    )


@pytest.mark.parametrize("delta", [0.25, 1.0, 3.0])
def test_turning_motion_and_bridge_together_changes_nothing(delta):
    """Rotating the horizontal ground motion clockwise by δ (a vector at azimuth α moves to
    α + δ) and the bridge axis from ψ to ψ + δ leaves the bridge components unchanged."""
    c, s = np.cos(delta), np.sin(delta)
    turn = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    for psi in AZIMUTHS:
        np.testing.assert_allclose(
            to_bridge_axes(ACC @ turn.T, psi + delta), to_bridge_axes(ACC, psi), atol=1e-12
        )


def test_left_axis_is_vertical_cross_longitudinal():
    """e_T = e_z × e_L (left of the direction of travel seen from above)."""
    for psi in AZIMUTHS:
        r = bridge_axes_matrix(psi)
        np.testing.assert_allclose(np.cross(r[2], r[0]), r[1], atol=1e-12)
