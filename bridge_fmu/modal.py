"""Modal analysis: natural frequencies, mass-normalised mode shapes, effective modal masses
and the dominant direction of each mode."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

__all__ = ["DIRECTIONS", "ModalResult", "eigen_solve", "energy_fractions"]

#: Direction labels, in the deck frame of each node.
DIRECTIONS = ("longitudinal", "lateral", "vertical", "torsional")

_DENSE_LIMIT = 400

START_SEED = 0
"""Seed of ARPACK's start vector: with it fixed, ``eigsh`` (whose default start is random)
gives the same modes in every process, so runs of the modal integrator repeat bit for bit."""


def eigen_solve(
    stiffness: sp.spmatrix,
    mass: sp.spmatrix,
    n_modes: int | None = None,
    cutoff_hz: float | None = None,
) -> tuple[NDArray, NDArray]:
    """Lowest eigenpairs of K·φ = ω²·M·φ.

    Parameters
    ----------
    stiffness, mass
        Symmetric K (positive definite: the structure is supported) and M, (n, n).
    n_modes
        Number of modes; all modes when both this and ``cutoff_hz`` are None.
    cutoff_hz
        Keep every mode below this frequency [Hz] (with ``n_modes``: at most that many).

    Returns
    -------
    omega : ndarray, shape (m,)
        Circular frequencies [rad/s], ascending.
    shapes : ndarray, shape (n, m)
        Mode shapes normalised to φᵀ·M·φ = 1.
    """
    n = stiffness.shape[0]
    want = n if n_modes is None else min(int(n_modes), n)
    if want < 1:
        raise ValueError("n_modes must be at least 1")
    if cutoff_hz is None and want < n - 1 and n > _DENSE_LIMIT:
        lam, phi = spla.eigsh(stiffness.tocsc(), k=want, M=mass.tocsc(), sigma=0.0, which="LM",
                              v0=_start_vector(n))
    elif cutoff_hz is not None and n > _DENSE_LIMIT:
        lam, phi = _eigsh_below(stiffness, mass, (2 * np.pi * cutoff_hz) ** 2, want)
    else:
        kd, md = stiffness.toarray(), mass.toarray()
        lam, phi = scipy.linalg.eigh(kd, md, subset_by_index=(0, want - 1))
    order = np.argsort(lam)
    lam, phi = lam[order], phi[:, order]
    if cutoff_hz is not None:
        keep = lam <= (2 * np.pi * cutoff_hz) ** 2
        lam, phi = lam[keep], phi[:, keep]
    if np.any(lam <= 0):
        raise RuntimeError("non-positive eigenvalue: the structure is not fully supported")
    norms = np.sqrt(np.einsum("im,im->m", phi, mass @ phi))
    return np.sqrt(lam), phi / norms


def _start_vector(n: int) -> NDArray:
    """ARPACK's start vector for n dofs: normal deviates of the fixed :data:`START_SEED`
    (generic, so no mode is missed the way a structured vector could miss it)."""
    return np.random.default_rng(START_SEED).standard_normal(n)


def _eigsh_below(
    stiffness: sp.spmatrix, mass: sp.spmatrix, lam_max: float, limit: int
) -> tuple[NDArray, NDArray]:
    """Eigenpairs with λ ≤ lam_max by shift-invert about 0, doubling k until one lies above."""
    n = stiffness.shape[0]
    k = min(20, limit, n - 2)
    while True:
        lam, phi = spla.eigsh(stiffness.tocsc(), k=k, M=mass.tocsc(), sigma=0.0, which="LM",
                              v0=_start_vector(n))
        if lam.max() > lam_max or k >= min(limit, n - 2):
            return lam, phi
        k = min(2 * k, limit, n - 2)


@dataclass(frozen=True)
class ModalResult:
    """Modes of the bridge.

    Attributes
    ----------
    frequencies_hz
        Natural frequencies [Hz], shape (m,).
    shapes
        Mass-normalised mode shapes on the independent dofs, shape (n_dofs, m).
    participation
        Participation factors Γ = φᵀ·Tᵀ·M·δ for ground translations (east, north, up)
        [kg^½], shape (m, 3).
    effective_mass_ratio
        Γ² over the total mass moved by each ground component, shape (m, 3).
    energy_fraction
        Share of each mode's kinetic energy in the deck-frame directions of
        :data:`DIRECTIONS` (longitudinal, lateral, vertical translation; torsion), (m, 4).
    directions
        Dominant direction of each mode (the largest ``energy_fraction``).
    """

    frequencies_hz: NDArray
    shapes: NDArray
    participation: NDArray
    effective_mass_ratio: NDArray
    energy_fraction: NDArray
    directions: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.frequencies_hz)

    def first(self, direction: str) -> int:
        """Index of the lowest mode whose dominant direction is ``direction``."""
        for i, d in enumerate(self.directions):
            if d == direction:
                return i
        raise ValueError(f"no {direction} mode among the first {len(self)}")

    def as_records(self) -> list[dict]:
        """One dictionary per mode (1-based index), for tables and JSON."""
        rows = []
        for i in range(len(self)):
            rows.append({
                "mode": i + 1,
                "frequency_hz": float(self.frequencies_hz[i]),
                "direction": self.directions[i],
                "effective_mass_ratio": {
                    axis: float(self.effective_mass_ratio[i, k])
                    for k, axis in enumerate(("east", "north", "up"))
                },
                "energy_fraction": {
                    d: float(self.energy_fraction[i, k]) for k, d in enumerate(DIRECTIONS)
                },
            })
        return rows


def energy_fractions(
    shapes_full: NDArray, mass_full: sp.spmatrix, node_frames: NDArray
) -> NDArray:
    """Kinetic-energy share of each deck-frame direction, shape (m, 4).

    Parameters
    ----------
    shapes_full
        Mode shapes on the full nodal dofs, shape (6·n_nodes, m).
    mass_full
        Mass on the full dofs.
    node_frames
        Deck frame (tangent, left, up) per node, shape (n_nodes, 3, 3).
    """
    n_nodes = len(node_frames)
    phi = shapes_full.reshape(n_nodes, 6, -1)
    out = np.zeros((shapes_full.shape[1], 4))
    # (axis column of the node frame, translation or rotation block) per direction
    for c, (column, block) in enumerate(((0, 0), (1, 0), (2, 0), (0, 3))):
        axis = node_frames[:, :, column]
        comp = np.einsum("nk,nkm->nm", axis, phi[:, block:block + 3])
        proj = np.zeros_like(phi)
        proj[:, block:block + 3] = axis[:, :, None] * comp[:, None, :]
        flat = proj.reshape(6 * n_nodes, -1)
        out[:, c] = np.einsum("im,im->m", flat, mass_full @ flat)
    return out / out.sum(axis=1, keepdims=True)
