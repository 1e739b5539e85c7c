"""Track alignment by arc length: tangents, clothoid transitions and circular arcs, with cant.

The same description serves the vehicle (its moving trajectory frame) and the bridge (the
deck axis and the contact-point positions). Frames and signs follow DEVELOPERS.md:

- global frame G: x East, y North, z Up;
- the alignment is the line's reference axis, parametrised by its arc length σ [m]; its
  azimuth ψ(σ) is the heading clockwise from North [rad]; its curvature κ(σ) [1/m] is
  positive for a curve turning left, so dψ/dσ = −κ;
- a track is the line parallel to the reference axis at lateral offset e [m] (positive to the
  left); its own arc length s [m] satisfies ds = (1 − κ·e)·dσ;
- the horizontal track frame H(s) has x along the track, y horizontal to the left, z up; the
  canted track frame T(s) is H rotated about x by the cant angle φ(s) (positive when the right
  rail is higher), so that in H, y_T = (0, cos φ, −sin φ) and z_T = (0, sin φ, cos φ).

Curvature and cant vary linearly along a clothoid and are constant on tangents and arcs.
All evaluations are vectorised over arc lengths.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Alignment", "Arc", "Clothoid", "Segment", "Tangent", "TrackLine"]

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(12)


@dataclass(frozen=True)
class Segment:
    """A piece of alignment with linearly varying curvature [1/m] and cant [rad].

    Parameters
    ----------
    length
        Length along the reference axis [m], > 0.
    curvature_start, curvature_end
        Curvature at the two ends [1/m]; positive turns left.
    cant_start, cant_end
        Cant angle at the two ends [rad]; positive raises the right rail.
    """

    length: float
    curvature_start: float = 0.0
    curvature_end: float = 0.0
    cant_start: float = 0.0
    cant_end: float = 0.0

    def __post_init__(self) -> None:
        if not np.isfinite(self.length) or self.length <= 0.0:
            raise ValueError(f"segment length must be positive and finite, got {self.length!r}")
        for name in ("curvature_start", "curvature_end", "cant_start", "cant_end"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"segment {name} must be finite")
        if abs(self.cant_start) >= np.pi / 4 or abs(self.cant_end) >= np.pi / 4:
            raise ValueError("cant angle must be below 45 degrees")


def Tangent(length: float) -> Segment:
    """A straight segment [m] without cant."""
    return Segment(length)


def Arc(length: float, curvature: float, cant: float = 0.0) -> Segment:
    """A circular arc of constant curvature [1/m] and cant [rad]."""
    return Segment(length, curvature, curvature, cant, cant)


def Clothoid(
    length: float,
    curvature_start: float,
    curvature_end: float,
    cant_start: float = 0.0,
    cant_end: float = 0.0,
) -> Segment:
    """A transition curve whose curvature and cant vary linearly with arc length."""
    return Segment(length, curvature_start, curvature_end, cant_start, cant_end)


class Alignment:
    """The reference axis of a railway line, as a chain of segments.

    Parameters
    ----------
    segments
        The segments in order of increasing arc length σ, which starts at 0.
    azimuth0
        Heading at σ = 0, clockwise from North [rad].
    origin
        Position of σ = 0 in G, (east, north) [m].

    Evaluation outside [0, length] extends the first and last segments' curvature and cant
    (a query slightly beyond the ends is common when a train's wheels straddle them).
    """

    def __init__(
        self,
        segments: list[Segment] | tuple[Segment, ...],
        azimuth0: float = 0.0,
        origin: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        if not segments:
            raise ValueError("an alignment needs at least one segment")
        self.segments = tuple(segments)
        self.azimuth0 = float(azimuth0)
        self.origin = np.asarray(origin, dtype=float)
        lengths = np.array([seg.length for seg in self.segments])
        self._starts = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
        self._lengths = lengths
        self._k0 = np.array([seg.curvature_start for seg in self.segments])
        self._k1 = np.array([seg.curvature_end for seg in self.segments])
        self._c0 = np.array([seg.cant_start for seg in self.segments])
        self._c1 = np.array([seg.cant_end for seg in self.segments])
        self.length = float(lengths.sum())
        # heading and position at each segment start, by exact integration piece by piece
        psi = [self.azimuth0]
        for i in range(len(self.segments) - 1):
            psi.append(psi[-1] - 0.5 * (self._k0[i] + self._k1[i]) * lengths[i])
        self._psi_start = np.array(psi)
        pos = [self.origin.copy()]
        for i in range(len(self.segments) - 1):
            pos.append(pos[-1] + self._chord(np.array([i]), np.array([lengths[i]]))[0])
        self._pos_start = np.array(pos)

    @classmethod
    def circular(
        cls, radius: float, length: float, cant: float = 0.0, azimuth0: float = 0.0
    ) -> Alignment:
        """One arc of ``radius`` [m] turning left (negative radius turns right, ``inf`` is
        straight), ``length`` [m] long, with constant ``cant`` [rad]."""
        if radius == 0 or not np.isfinite(length) or length <= 0:
            raise ValueError("radius must be non-zero and length positive")
        curvature = 0.0 if np.isinf(radius) else 1.0 / radius
        return cls([Arc(length, curvature, cant)], azimuth0=azimuth0)

    @classmethod
    def circular_through(
        cls, radius: float, length: float, azimuth: float, at: float, cant: float = 0.0
    ) -> Alignment:
        """Like :meth:`circular`, with heading ``azimuth`` [rad] at reference arc length
        ``at`` [m] instead of at the start (dψ/dσ = −κ): the line through a bridge whose
        start, ``at`` metres along the line, has heading ``azimuth``."""
        curvature = 0.0 if np.isinf(radius) else 1.0 / radius
        return cls.circular(radius, length, cant=cant, azimuth0=azimuth + curvature * at)

    # -- piecewise quantities -------------------------------------------------------------
    def _locate(self, sigma: NDArray) -> tuple[NDArray, NDArray]:
        idx = np.searchsorted(self._starts, sigma, side="right") - 1
        idx = np.clip(idx, 0, len(self.segments) - 1)
        return idx, sigma - self._starts[idx]

    def curvature(self, sigma: ArrayLike) -> NDArray:
        """Curvature κ(σ) [1/m], positive turning left."""
        idx, loc = self._locate(np.asarray(sigma, dtype=float))
        return self._k0[idx] + (self._k1[idx] - self._k0[idx]) * loc / self._lengths[idx]

    def curvature_rate(self, sigma: ArrayLike) -> NDArray:
        """dκ/dσ [1/m²] (piecewise constant)."""
        idx, _ = self._locate(np.asarray(sigma, dtype=float))
        return (self._k1[idx] - self._k0[idx]) / self._lengths[idx]

    def cant(self, sigma: ArrayLike) -> NDArray:
        """Cant angle φ(σ) [rad], positive when the right rail is higher."""
        idx, loc = self._locate(np.asarray(sigma, dtype=float))
        return self._c0[idx] + (self._c1[idx] - self._c0[idx]) * loc / self._lengths[idx]

    def cant_rate(self, sigma: ArrayLike) -> NDArray:
        """dφ/dσ [rad/m] (piecewise constant)."""
        idx, _ = self._locate(np.asarray(sigma, dtype=float))
        return (self._c1[idx] - self._c0[idx]) / self._lengths[idx]

    def _heading_in(self, idx: NDArray, loc: NDArray) -> NDArray:
        k0 = self._k0[idx]
        dk = (self._k1[idx] - k0) / self._lengths[idx]
        return self._psi_start[idx] - (k0 * loc + 0.5 * dk * loc**2)

    def azimuth(self, sigma: ArrayLike) -> NDArray:
        """Heading ψ(σ) clockwise from North [rad]."""
        idx, loc = self._locate(np.asarray(sigma, dtype=float))
        return self._heading_in(idx, loc)

    def _chord(self, idx: NDArray, loc: NDArray) -> NDArray:
        """Displacement (east, north) from segment start to local arc length ``loc``.

        Gauss–Legendre quadrature of (sin ψ, cos ψ); 12 points integrate the clothoid's
        heading (quadratic in σ) to round-off for any realistic segment.
        """
        nodes = 0.5 * loc[:, None] * (_GAUSS_X[None, :] + 1.0)
        psi = self._heading_in(np.repeat(idx[:, None], nodes.shape[1], axis=1), nodes)
        w = 0.5 * loc[:, None] * _GAUSS_W[None, :]
        return np.stack([(w * np.sin(psi)).sum(axis=1), (w * np.cos(psi)).sum(axis=1)], axis=1)

    def position(self, sigma: ArrayLike) -> NDArray:
        """Position of the reference axis in G, shape (n, 2): (east, north) [m]."""
        sig = np.atleast_1d(np.asarray(sigma, dtype=float))
        idx, loc = self._locate(sig)
        return self._pos_start[idx] + self._chord(idx, loc)

    def tangent(self, sigma: ArrayLike) -> NDArray:
        """Unit tangent (east, north), shape (n, 2)."""
        psi = np.atleast_1d(self.azimuth(sigma))
        return np.stack([np.sin(psi), np.cos(psi)], axis=1)

    def left_normal(self, sigma: ArrayLike) -> NDArray:
        """Unit horizontal normal pointing left (east, north), shape (n, 2)."""
        psi = np.atleast_1d(self.azimuth(sigma))
        return np.stack([-np.cos(psi), np.sin(psi)], axis=1)

    def track(self, offset: float) -> TrackLine:
        """The track whose centre line runs parallel at lateral ``offset`` [m] (+ left)."""
        return TrackLine(self, offset)


class TrackLine:
    """A track centre line parallel to an alignment, parametrised by its own arc length s.

    Parameters
    ----------
    alignment
        The reference axis.
    offset
        Lateral offset e of the track centre line from the reference axis [m], + left.
    """

    def __init__(self, alignment: Alignment, offset: float = 0.0) -> None:
        self.alignment = alignment
        self.offset = float(offset)
        kmax = max(np.abs(alignment._k0).max(), np.abs(alignment._k1).max())
        if kmax * abs(self.offset) >= 0.5:
            raise ValueError("track offset too large for the alignment's curvature")

    @cached_property
    def _table(self) -> tuple[NDArray, NDArray]:
        """σ ↔ s lookup: s(σ) = ∫(1 − κe)dσ, exact for piecewise linear κ on this grid."""
        al = self.alignment
        breaks = np.concatenate((al._starts, [al.length]))
        grid = np.unique(
            np.concatenate([np.linspace(a, b, max(2, int(np.ceil((b - a) / 0.5)) + 1))
                            for a, b in itertools.pairwise(breaks)])
        )
        mid = 0.5 * (grid[1:] + grid[:-1])
        ds = (1.0 - al.curvature(mid) * self.offset) * np.diff(grid)
        return grid, np.concatenate(([0.0], np.cumsum(ds)))

    @property
    def length(self) -> float:
        """Length of the track centre line over the alignment [m]."""
        return float(self._table[1][-1])

    def _scale(self, sigma: NDArray) -> NDArray:
        return 1.0 - self.alignment.curvature(sigma) * self.offset

    def sigma(self, s: ArrayLike) -> NDArray:
        """Reference arc length σ [m] of the track point at own arc length s [m]."""
        s = np.asarray(s, dtype=float)
        grid, svals = self._table
        sig = np.interp(s, svals, grid)
        # linear extension beyond the ends
        lo, hi = s < 0.0, s > svals[-1]
        if np.any(lo) or np.any(hi):
            sig = np.where(lo, s / self._scale(np.zeros_like(s)), sig)
            sig = np.where(hi, grid[-1] + (s - svals[-1]) / self._scale(grid[-1] + 0 * s), sig)
        return sig

    def s(self, sigma: ArrayLike) -> NDArray:
        """Own arc length s [m] of the track point abreast of reference arc length σ [m]."""
        sigma = np.asarray(sigma, dtype=float)
        grid, svals = self._table
        out = np.interp(sigma, grid, svals)
        lo, hi = sigma < 0.0, sigma > grid[-1]
        if np.any(lo) or np.any(hi):
            out = np.where(lo, sigma * self._scale(0 * sigma), out)
            out = np.where(hi, svals[-1] + (sigma - grid[-1]) * self._scale(grid[-1] + 0 * sigma),
                           out)
        return out

    def curvature(self, s: ArrayLike) -> NDArray:
        """Curvature of the track centre line κ/(1 − κe) [1/m], positive turning left."""
        k = self.alignment.curvature(self.sigma(s))
        return k / (1.0 - k * self.offset)

    def cant(self, s: ArrayLike) -> NDArray:
        """Cant angle φ [rad], positive when the right rail is higher."""
        return self.alignment.cant(self.sigma(s))

    def cant_rate(self, s: ArrayLike) -> NDArray:
        """dφ/ds [rad/m]."""
        sig = self.sigma(s)
        return self.alignment.cant_rate(sig) / self._scale(sig)

    def azimuth(self, s: ArrayLike) -> NDArray:
        """Heading clockwise from North [rad] (parallel lines share the heading)."""
        return self.alignment.azimuth(self.sigma(s))

    def position(self, s: ArrayLike) -> NDArray:
        """Position of the track centre line in G, shape (n, 3), z = 0 [m]."""
        sig = np.atleast_1d(self.sigma(s))
        xy = self.alignment.position(sig) + self.offset * self.alignment.left_normal(sig)
        return np.column_stack([xy, np.zeros(len(sig))])

    def horizontal_frame(self, s: ArrayLike) -> NDArray:
        """Frame H(s) in G, shape (n, 3, 3); columns are x_H, y_H, z_H."""
        psi = np.atleast_1d(self.azimuth(s))
        n = len(psi)
        frame = np.zeros((n, 3, 3))
        frame[:, 0, 0], frame[:, 1, 0] = np.sin(psi), np.cos(psi)
        frame[:, 0, 1], frame[:, 1, 1] = -np.cos(psi), np.sin(psi)
        frame[:, 2, 2] = 1.0
        return frame

    def frame(self, s: ArrayLike) -> NDArray:
        """Canted track frame T(s) in G, shape (n, 3, 3); columns are x_T, y_T, z_T."""
        h = self.horizontal_frame(s)
        phi = np.atleast_1d(self.cant(s))
        c, sn = np.cos(phi), np.sin(phi)
        rot = np.zeros((len(phi), 3, 3))
        rot[:, 0, 0] = 1.0
        rot[:, 1, 1], rot[:, 2, 1] = c, -sn
        rot[:, 1, 2], rot[:, 2, 2] = sn, c
        return h @ rot
