"""3D Euler–Bernoulli frame element: local stiffness and consistent mass, vectorised.

Degrees of freedom per node, in the element frame (x along the element):
``(u, v, w, θx, θy, θz)``; element order node 1 then node 2 (12 in all). Bending uses cubic
Hermitian shape functions (v with θz = dv/dx, w with θy = −dw/dx), axial displacement and
twist use linear ones. The mass matrix is the consistent one, with the torsional mass moment
of inertia; rotary inertia of bending is neglected (Euler–Bernoulli).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["element_rotation_blocks", "local_mass", "local_stiffness"]

# dof indices of the two bending planes, ordered (v1, θ1, v2, θ2), and the sign that turns
# the element rotation into dv/dx (θz = v', θy = −w')
_PLANE_XY = np.array([1, 5, 7, 11])
_PLANE_XZ = np.array([2, 4, 8, 10])
_SIGN_XZ = np.array([1.0, -1.0, 1.0, -1.0])
_AXIAL = np.array([0, 6])
_TWIST = np.array([3, 9])


def _hermite_stiffness(length: NDArray) -> NDArray:
    """Bending stiffness of unit EI for (v1, v1', v2, v2'), shape (n, 4, 4)."""
    L = length[:, None, None]
    k = np.array([[12.0, 6.0, -12.0, 6.0], [6.0, 4.0, -6.0, 2.0],
                  [-12.0, -6.0, 12.0, -6.0], [6.0, 2.0, -6.0, 4.0]])
    powers = np.array([[3, 2, 3, 2], [2, 1, 2, 1], [3, 2, 3, 2], [2, 1, 2, 1]])
    return k / L**powers


def _hermite_mass(length: NDArray) -> NDArray:
    """Consistent bending mass of unit mass per length for (v1, v1', v2, v2'), (n, 4, 4)."""
    L = length[:, None, None]
    m = np.array([[156.0, 22.0, 54.0, -13.0], [22.0, 4.0, 13.0, -3.0],
                  [54.0, 13.0, 156.0, -22.0], [-13.0, -3.0, -22.0, 4.0]])
    powers = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])
    return m * L**powers * L / 420.0


def _place(out: NDArray, dofs: NDArray, block: NDArray, factor: NDArray) -> None:
    out[:, dofs[:, None], dofs[None, :]] += factor[:, None, None] * block


def local_stiffness(
    length: NDArray,
    youngs_modulus: NDArray,
    shear_modulus: NDArray,
    area: NDArray,
    i_y: NDArray,
    i_z: NDArray,
    torsion_constant: NDArray,
) -> NDArray:
    """Element stiffness matrices in the element frame.

    Parameters
    ----------
    length
        Element lengths L [m], shape (n,).
    youngs_modulus, shear_modulus
        E, G [Pa], shape (n,) or scalars.
    area, i_y, i_z, torsion_constant
        A [m²], I_y, I_z, J [m⁴] (already multiplied by any cracking factor), (n,) or scalars.

    Returns
    -------
    ndarray, shape (n, 12, 12)
        Symmetric stiffness [N/m, N, N·m] in the dof order of the module docstring.
    """
    length = np.asarray(length, float)
    n = len(length)
    E, G, A, Iy, Iz, J = (np.broadcast_to(np.asarray(x, float), (n,))
                          for x in (youngs_modulus, shear_modulus, area, i_y, i_z,
                                    torsion_constant))
    k = np.zeros((n, 12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    _place(k, _AXIAL, bar, E * A / length)
    _place(k, _TWIST, bar, G * J / length)
    hb = _hermite_stiffness(length)
    _place(k, _PLANE_XY, hb, E * Iz)
    _place(k, _PLANE_XZ, hb * np.outer(_SIGN_XZ, _SIGN_XZ), E * Iy)
    return k


def local_mass(length: NDArray, mass_per_length: NDArray, rotary_per_length: NDArray) -> NDArray:
    """Consistent element mass matrices in the element frame.

    Parameters
    ----------
    length
        Element lengths L [m], shape (n,).
    mass_per_length
        Translational mass μ [kg/m], (n,) or scalar.
    rotary_per_length
        Mass moment of inertia about the element axis per length [kg·m²/m], (n,) or scalar.

    Returns
    -------
    ndarray, shape (n, 12, 12)
        Symmetric mass [kg, kg·m, kg·m²].
    """
    length = np.asarray(length, float)
    n = len(length)
    mu = np.broadcast_to(np.asarray(mass_per_length, float), (n,))
    jp = np.broadcast_to(np.asarray(rotary_per_length, float), (n,))
    m = np.zeros((n, 12, 12))
    bar = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    _place(m, _AXIAL, bar, mu * length)
    _place(m, _TWIST, bar, jp * length)
    hm = _hermite_mass(length)
    _place(m, _PLANE_XY, hm, mu)
    _place(m, _PLANE_XZ, hm * np.outer(_SIGN_XZ, _SIGN_XZ), mu)
    return m


def element_rotation_blocks(frames: NDArray) -> NDArray:
    """Transformation Λ from global to element dofs, Λ = blockdiag(Rᵀ, Rᵀ, Rᵀ, Rᵀ).

    Parameters
    ----------
    frames
        Element frames R, shape (n, 3, 3); columns are the element axes in G.

    Returns
    -------
    ndarray, shape (n, 12, 12)
    """
    n = len(frames)
    lam = np.zeros((n, 12, 12))
    rt = np.transpose(frames, (0, 2, 1))
    for b in range(4):
        lam[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = rt
    return lam
