"""Interpolation of the deck displacement field at arbitrary points of its cross-sections.

A point P rigidly attached to the cross-section at deck arc length σ (a rail-head contact
point, or the deck axis itself) moves with the element under it: with the element's centroid
displacement u_c(x) and rotation θ(x) from the frame element's shape functions (Hermitian
for bending, linear for axial displacement and twist),

    u_P = u_c(x) + θ(x) × r,

r being the vector from the element axis point at x to P. The station along a deck element
follows the arc, x = L_e·(σ − σ_a)/(σ_b − σ_a), so the interpolation is continuous from one
element to the next. The resulting 3×12 matrix N (global element dofs to the global
displacement of P) gives both the rail displacement, N·q, and the consistent nodal load of a
force F at P, Nᵀ·F: the two are transposes by construction (virtual work).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bridge_fmu.mesh import BridgeMesh
from vehicle_fmu.track import TrackLine

__all__ = ["DeckInterpolation", "section_point_matrix"]


def section_point_matrix(x: NDArray, length: NDArray, r: NDArray) -> NDArray:
    """Local interpolation matrix of a point of the cross-section at station x.

    Parameters
    ----------
    x
        Station along the element [m], shape (n,) (0 at node 1, ``length`` at node 2).
    length
        Element length [m], shape (n,).
    r
        Offset of the point from the element axis at x, element frame [m], shape (n, 3).

    Returns
    -------
    ndarray, shape (n, 3, 12)
        Displacement of the point in the element frame per element dof (element frame,
        order of :mod:`bridge_fmu.frame_element`).
    """
    L = length
    xi = x / L
    n = len(xi)
    lin = np.stack([1.0 - xi, xi], axis=1)
    herm = np.stack([1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3),
                     3 * xi**2 - 2 * xi**3, L * (-(xi**2) + xi**3)], axis=1)
    dherm = np.stack([(-6 * xi + 6 * xi**2) / L, 1 - 4 * xi + 3 * xi**2,
                      (6 * xi - 6 * xi**2) / L, -2 * xi + 3 * xi**2], axis=1)
    trans = np.zeros((n, 3, 12))
    rot = np.zeros((n, 3, 12))
    trans[:, 0, [0, 6]] = lin
    trans[:, 1, [1, 5, 7, 11]] = herm
    trans[:, 2, [2, 4, 8, 10]] = herm * np.array([1.0, -1.0, 1.0, -1.0])
    rot[:, 0, [3, 9]] = lin
    rot[:, 1, [2, 4, 8, 10]] = -dherm * np.array([1.0, -1.0, 1.0, -1.0])
    rot[:, 2, [1, 5, 7, 11]] = dherm
    # θ × r = −r × θ
    rx, ry, rz = r[:, 0, None], r[:, 1, None], r[:, 2, None]
    cross = np.stack([rot[:, 1] * rz - rot[:, 2] * ry,
                      rot[:, 2] * rx - rot[:, 0] * rz,
                      rot[:, 0] * ry - rot[:, 1] * rx], axis=1)
    return trans + cross


class DeckInterpolation:
    """Point interpolation on the deck elements of a mesh (vectorised over points).

    Parameters
    ----------
    mesh
        The bridge mesh; only its deck elements are used.
    """

    def __init__(self, mesh: BridgeMesh) -> None:
        self.mesh = mesh
        ne = mesh.n_deck_elements
        self._sigma = mesh.deck_sigma
        self._frames = mesh.element_frames[:ne]
        self._length = mesh.element_length[:ne]
        self._start = mesh.nodes[mesh.connectivity[:ne, 0]]
        self._dofs = mesh.element_dofs()[:ne]

    @property
    def length(self) -> float:
        """Deck length [m]."""
        return float(self._sigma[-1])

    def locate(self, sigma: NDArray) -> NDArray:
        """Deck element index under each arc length σ [m] (end elements beyond the ends)."""
        idx = np.searchsorted(self._sigma, sigma, side="right") - 1
        return np.clip(idx, 0, len(self._length) - 1)

    def track_sigma(self, track: NDArray, s: NDArray) -> NDArray:
        """Deck arc length σ [m] abreast of points at arc length s [m] on tracks j (1-based)."""
        sigma = np.empty(len(s))
        for j in np.unique(track):
            if not 1 <= j <= len(self.mesh.tracks):
                raise ValueError(f"track {j} does not exist on the bridge")
            sel = track == j
            sigma[sel] = self.mesh.tracks[j - 1].sigma(s[sel])
        return sigma

    def locate_points(self, track: NDArray, s: NDArray) -> NDArray:
        """Deck element under points at arc length s [m] on tracks j (1-based)."""
        return self.locate(self.track_sigma(track, s))

    def element_dofs(self, elem: NDArray) -> NDArray:
        """Full dof indices of deck elements, shape (n, 12)."""
        return self._dofs[elem]

    def point_matrix(self, elem: NDArray, sigma: NDArray, position: NDArray) -> NDArray:
        """Global interpolation matrices of points rigidly attached to the deck.

        Parameters
        ----------
        elem
            Deck element carrying each point, shape (n,).
        sigma
            Arc length of the cross-section of each point [m], shape (n,).
        position
            Undeformed position of each point in G [m], shape (n, 3).

        Returns
        -------
        ndarray, shape (n, 3, 12)
            Global displacement of each point per global dof of its element.
        """
        R = self._frames[elem]
        L = self._length[elem]
        s0, s1 = self._sigma[elem], self._sigma[elem + 1]
        x = L * (sigma - s0) / (s1 - s0)
        r = np.einsum("nji,nj->ni", R, position - self._start[elem])
        r[:, 0] -= x
        local = section_point_matrix(x, L, r)
        # R·local_b·Rᵀ for the four 3×3 blocks b at once: rows (i, b) of R·local times Rᵀ
        n = len(elem)
        left = (R @ local).reshape(n, 12, 3)
        return (left @ np.transpose(R, (0, 2, 1))).reshape(n, 3, 12)

    def rail_matrices(
        self, track: NDArray, s: NDArray, y: NDArray, elem: NDArray | None = None
    ) -> tuple[NDArray, NDArray]:
        """Interpolation of contact points on the rails, components in the track frame T.

        Parameters
        ----------
        track
            Track index j (1-based) of each point, shape (n,).
        s
            Arc length along the track [m], shape (n,).
        y
            Lateral position in T from the track centre line [m], shape (n,).
        elem
            Deck element carrying each point; located from s when None. Passing it keeps the
            element fixed, so that the matrices are smooth in s (for derivatives).

        Returns
        -------
        B : ndarray, shape (n, 3, 12)
            Displacement components (x_T, y_T, z_T) of each point per global element dof.
        elem : ndarray, shape (n,)
            The deck element of each point.
        """
        sigma, position, frame = self.rail_points(track, s, y)
        if elem is None:
            elem = self.locate(sigma)
        N = self.point_matrix(elem, sigma, position)
        return np.einsum("nji,njk->nik", frame, N), elem

    def rail_points(self, track: NDArray, s: NDArray, y: NDArray
                    ) -> tuple[NDArray, NDArray, NDArray]:
        """Deck arc length σ [m] (n,), position in G [m] (n, 3) and track frame T (n, 3, 3)
        of points at arc length s [m] and lateral position y [m] on tracks j (1-based)."""
        n = len(s)
        if n and track.min() == track.max():  # one track: no selections to gather, scatter
            line = self._track_line(track[0])
            geometry = line.points(s)
            return (line.sigma(s), geometry.position + y[:, None] * geometry.frame[:, :, 1],
                    geometry.frame)
        sigma = np.empty(n)
        position = np.empty((n, 3))
        frame = np.empty((n, 3, 3))
        for j in np.unique(track):
            sel = track == j
            line = self._track_line(j)
            sigma[sel] = line.sigma(s[sel])
            geometry = line.points(s[sel])  # frame and position from one compiled lookup
            frame[sel] = geometry.frame
            position[sel] = geometry.position + y[sel, None] * geometry.frame[:, :, 1]
        return sigma, position, frame

    def _track_line(self, j: int) -> TrackLine:
        """The line of track j (1-based); ValueError for a track the bridge does not carry."""
        if not 1 <= j <= len(self.mesh.tracks):
            raise ValueError(f"track {j} does not exist on the bridge")
        return self.mesh.tracks[j - 1]

    def element_geometry(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Deck element frames (ne, 3, 3), lengths [m] (ne,), node arc lengths σ [m]
        (ne + 1,) and start-node positions in G [m] (ne, 3), C-contiguous."""
        c = np.ascontiguousarray
        return c(self._frames), c(self._length), c(self._sigma), c(self._start)

    def deck_axis_matrices(self, sigma: NDArray) -> tuple[NDArray, NDArray]:
        """Interpolation of deck-axis points, components (tangent, left, up).

        Returns
        -------
        B : ndarray, shape (n, 3, 12)
            Displacement components per global element dof; rows 0–2 translation.
        elem : ndarray, shape (n,)
        """
        sigma = np.atleast_1d(np.asarray(sigma, float))
        al = self.mesh.alignment
        position = np.column_stack([al.position(sigma), np.full(len(sigma),
                                                                self.mesh.nodes[0, 2])])
        psi = np.atleast_1d(al.azimuth(sigma))
        frame = np.zeros((len(sigma), 3, 3))
        frame[:, 0, 0], frame[:, 1, 0] = np.sin(psi), np.cos(psi)
        frame[:, 0, 1], frame[:, 1, 1] = -np.cos(psi), np.sin(psi)
        frame[:, 2, 2] = 1.0
        elem = self.locate(sigma)
        N = self.point_matrix(elem, sigma, position)
        return np.einsum("nji,njk->nik", frame, N), elem
