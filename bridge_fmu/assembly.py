"""Assembly of the global stiffness and mass matrices, traffic mass and seismic influence.

Matrices are assembled on the full nodal dofs of :class:`bridge_fmu.mesh.BridgeMesh` and
reduced to the independent dofs with its transformation T (K = Tᵀ·K_full·T).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from bridge_fmu.deck_interpolation import DeckInterpolation
from bridge_fmu.frame_element import element_rotation_blocks, local_mass, local_stiffness
from bridge_fmu.mesh import BridgeMesh

__all__ = ["assemble_full", "ground_influence", "reduce", "traffic_mass"]

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)


def _scatter(mesh: BridgeMesh, dofs: NDArray, blocks: NDArray) -> sp.csr_matrix:
    n = 6 * len(mesh.nodes)
    rows = np.broadcast_to(dofs[:, :, None], blocks.shape).ravel()
    cols = np.broadcast_to(dofs[:, None, :], blocks.shape).ravel()
    return sp.csr_matrix((blocks.ravel(), (rows, cols)), shape=(n, n))


def assemble_full(mesh: BridgeMesh) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Stiffness [N/m] and consistent mass [kg] on the full nodal dofs (6 per node, G)."""
    p = mesh.properties
    L = mesh.element_length
    k_loc = local_stiffness(L, p["E"], p["G"], p["A"], p["Iy"], p["Iz"], p["J"])
    m_loc = local_mass(L, p["mu"], p["jp"])
    lam = element_rotation_blocks(mesh.element_frames)
    lam_t = np.transpose(lam, (0, 2, 1))
    dofs = mesh.element_dofs()
    return _scatter(mesh, dofs, lam_t @ k_loc @ lam), _scatter(mesh, dofs, lam_t @ m_loc @ lam)


def traffic_mass(
    mesh: BridgeMesh, mass_per_length: float, tracks: tuple[int, ...]
) -> sp.csr_matrix:
    """Consistent mass of a line mass [kg/m of track] on the centre line of the rail-head
    plane of each listed track (1-based), on the full dofs.

    The mass rides at the track's eccentricity and height, so it adds the lateral–torsional
    coupling of the real traffic; 4-point Gauss quadrature per deck element is exact for the
    products of the (cubic) shape functions on a straight element.
    """
    interp = DeckInterpolation(mesh)
    ne = mesh.n_deck_elements
    s0, s1 = mesh.deck_sigma[:-1], mesh.deck_sigma[1:]
    sigma = (0.5 * (s0 + s1))[:, None] + 0.5 * (s1 - s0)[:, None] * _GAUSS_X[None, :]
    weight = 0.5 * (s1 - s0)[:, None] * _GAUSS_W[None, :]
    elem = np.repeat(np.arange(ne), len(_GAUSS_X))
    total = sp.csr_matrix((6 * len(mesh.nodes),) * 2)
    for j in tracks:
        line = mesh.tracks[j - 1]
        sig = sigma.ravel()
        kappa = mesh.alignment.curvature(sig)
        ds_dsigma = 1.0 - kappa * line.offset
        N = interp.point_matrix(elem, sig, line.position(line.s(sig)))
        w = (weight.ravel() * ds_dsigma * mass_per_length)[:, None, None]
        blocks = w * np.einsum("nji,njk->nik", N, N)
        total = total + _scatter(mesh, interp.element_dofs(elem), blocks)
    return total


def ground_influence(mesh: BridgeMesh, mass_full: sp.spmatrix) -> tuple[NDArray, NDArray]:
    """Seismic influence of a uniform ground translation (relative formulation).

    Returns
    -------
    load : ndarray, shape (n_dofs, 3)
        Tᵀ·M_full·δ: the seismic load is F = −load · a_g for a ground acceleration a_g
        (east, north, up) [m/s²]; δ holds the rigid-body translations in G.
    total_mass : ndarray, shape (3,)
        δᵀ·M_full·δ, the total mass moved by each ground component [kg].
    """
    n = len(mesh.nodes)
    delta = np.zeros((6 * n, 3))
    for d in range(3):
        delta[d::6, d] = 1.0
    md = mass_full @ delta
    return mesh.transformation.T @ md, np.einsum("id,id->d", delta, md)


def reduce(mesh: BridgeMesh, matrix: sp.spmatrix) -> sp.csc_matrix:
    """Tᵀ·A·T on the independent dofs."""
    t = mesh.transformation
    out = (t.T @ matrix @ t).tocsc()
    out.eliminate_zeros()
    return out
