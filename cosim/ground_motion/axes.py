"""Ground acceleration on the axes of a bridge (or any line) at azimuth ψ.

For a reference axis heading at azimuth ψ (clockwise from North, DEVELOPERS.md frames), the
bridge axes in the global frame G (east, north, up) are

* longitudinal  e_L = ( sin ψ,  cos ψ, 0)   along the direction of increasing arc length,
* transverse    e_T = (−cos ψ,  sin ψ, 0)   horizontal, positive to the left (as y of frame H),
* vertical      e_V = (0, 0, 1)             up.

The map is a rotation about the vertical, so it keeps the horizontal norm and is undone by its
transpose.
"""

from __future__ import annotations

import numpy as np


def bridge_axes_matrix(azimuth_rad: float) -> np.ndarray:
    """Rotation R (3, 3) whose rows are e_L, e_T, e_V in G: ``a_bridge = R @ a_enu``."""
    s, c = np.sin(azimuth_rad), np.cos(azimuth_rad)
    return np.array([[s, c, 0.0], [-c, s, 0.0], [0.0, 0.0, 1.0]])


def to_bridge_axes(acc_enu: np.ndarray, azimuth_rad: float) -> np.ndarray:
    """Components of ground acceleration on the bridge axes.

    Parameters
    ----------
    acc_enu
        Acceleration in G (east, north, up) [m/s²], shape (3,) or (n, 3).
    azimuth_rad
        Azimuth ψ of the axis, clockwise from North [rad].

    Returns
    -------
    numpy.ndarray
        (longitudinal, transverse-left, vertical) [m/s²], same shape as ``acc_enu``.
    """
    return np.asarray(acc_enu, dtype=float) @ bridge_axes_matrix(azimuth_rad).T


def from_bridge_axes(acc_ltv: np.ndarray, azimuth_rad: float) -> np.ndarray:
    """Inverse of :func:`to_bridge_axes`: (longitudinal, transverse, vertical) back to G."""
    return np.asarray(acc_ltv, dtype=float) @ bridge_axes_matrix(azimuth_rad)
