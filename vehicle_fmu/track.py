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
All evaluations are vectorised over arc lengths. :meth:`TrackLine.points` returns every
quantity of a set of points from one lookup (a compiled kernel), for the per-step use of the
vehicle; the separate methods are the reference it is tested against.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

__all__ = ["Alignment", "Arc", "Clothoid", "Segment", "Tangent", "TrackLine", "TrackPoints"]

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

        On a tangent or a circular arc (constant curvature κ) in closed form: the chord
        2·sin(κ·loc/2)/κ (loc on a tangent) along the heading at loc/2. On a transition,
        Gauss–Legendre quadrature of (sin ψ, cos ψ); 12 points integrate the clothoid's
        heading (quadratic in σ) to round-off for any realistic segment.
        """
        out = np.empty((len(idx), 2))
        k0 = self._k0[idx]
        uniform = self._k1[idx] == k0
        k, length = k0[uniform], loc[uniform]
        half = 0.5 * k * length
        chord = np.where(k != 0.0, 2.0 * np.sin(half) / np.where(k != 0.0, k, 1.0), length)
        mid = self._psi_start[idx[uniform]] - half
        out[uniform] = np.column_stack([chord * np.sin(mid), chord * np.cos(mid)])
        ramp = ~uniform
        if ramp.any():
            nodes = 0.5 * loc[ramp, None] * (_GAUSS_X[None, :] + 1.0)
            psi = self._heading_in(np.repeat(idx[ramp, None], nodes.shape[1], axis=1), nodes)
            w = 0.5 * loc[ramp, None] * _GAUSS_W[None, :]
            out[ramp] = np.column_stack([(w * np.sin(psi)).sum(axis=1),
                                         (w * np.cos(psi)).sum(axis=1)])
        return out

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


@dataclass(frozen=True)
class TrackPoints:
    """Geometry of a track centre line at n arc lengths s (:meth:`TrackLine.points`).

    Attributes
    ----------
    curvature, curvature_rate
        Curvature of the track centre line κ/(1 − κe) [1/m], positive turning left, and its
        derivative along s [1/m²], shape (n,).
    cant, cant_rate, cant_rate_rate
        Cant angle φ [rad] (positive when the right rail is higher), dφ/ds [rad/m] and
        d²φ/ds² [rad/m²] (non-zero on an offset track where κ varies), shape (n,).
    frame
        Canted track frame T(s) in G, columns x_T, y_T, z_T, shape (n, 3, 3).
    position
        Position of the centre line in G [m], z = 0, shape (n, 3).
    """

    curvature: NDArray
    curvature_rate: NDArray
    cant: NDArray
    cant_rate: NDArray
    cant_rate_rate: NDArray
    frame: NDArray
    position: NDArray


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

    def points(self, s: ArrayLike) -> TrackPoints:
        """Every quantity of :class:`TrackPoints` at arc lengths ``s`` [m], shape (n,).

        Equal to round-off to :meth:`curvature`, :meth:`cant`, :meth:`cant_rate`,
        :meth:`frame` and :meth:`position` (and to the alignment's curvature rate over the
        scale factor cubed), from one σ(s) lookup and one segment search per point; the
        positions use the same quadrature summed in the same order. Outside the table, σ(s)
        is extended linearly as by :meth:`sigma`.
        """
        s = np.ascontiguousarray(s, dtype=float).reshape(-1)
        n = len(s)
        points = TrackPoints(np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n),
                             np.empty((n, 3, 3)), np.empty((n, 3)))
        _track_points(s, *self.kernel_tables, points.curvature, points.curvature_rate,
                      points.cant, points.cant_rate, points.cant_rate_rate, points.frame,
                      points.position)
        return points

    def uniform_frames(self, s: ArrayLike, margin: float
                       ) -> tuple[NDArray, float, float] | None:
        """The canted frames T(s) (n, 3, 3) at arc lengths ``s`` [m] where
        :meth:`uniform_around` holds with ``margin`` [m] (``None`` elsewhere), in one compiled
        call, and the one curvature κ [1/m] and cant φ [rad] of the stretch (those of the
        first point): the frames, curvature and cant of :meth:`points`, bit for bit, without
        its positions and rates."""
        s = np.ascontiguousarray(s, dtype=float).reshape(-1)
        n = len(s)
        kappa, phi, frame = np.empty(n), np.empty(n), np.empty((n, 3, 3))
        if not _uniform_frames(s, float(margin), *self.kernel_tables, kappa, phi, frame):
            return None
        return frame, float(kappa[0]), float(phi[0])

    def uniform_around(self, s: ArrayLike, margin: float) -> bool:
        """Whether curvature and cant have one constant value over [min(s) − margin,
        max(s) + margin] [m] (the interval lies on one tangent or arc, or on adjacent ones
        alike), so that frames in it differ by a rigid motion only."""
        s = np.asarray(s, dtype=float).reshape(-1)
        return _uniform_around(s, float(margin), *self.kernel_tables)

    @cached_property
    def kernel_tables(self) -> tuple[NDArray, NDArray, float, NDArray]:
        """What the compiled track kernels take after the arc lengths (and a margin): the
        σ ↔ s table (σ grid, s values), the lateral offset [m] and the segment table."""
        grid, svals = self._table
        return grid, svals, self.offset, self._segment_table

    @cached_property
    def _segment_table(self) -> NDArray:
        """Per segment: start, length, κ0, κ1, φ0, φ1, ψ at the start, east, north (nseg, 9)."""
        al = self.alignment
        return np.column_stack([al._starts, al._lengths, al._k0, al._k1, al._c0, al._c1,
                                al._psi_start, al._pos_start])


@njit(cache=True)
def _bisect_right(a: NDArray, x: float) -> int:
    """np.searchsorted(a, x, side="right") for increasing ``a``: the number of a[i] ≤ x."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(cache=True)
def _interp(x: float, xp: NDArray, fp: NDArray) -> float:
    """np.interp on increasing ``xp`` (constant beyond the ends)."""
    last = xp.shape[0] - 1
    if x >= xp[last]:
        return fp[last]
    if x <= xp[0]:
        return fp[0]
    j = _bisect_right(xp, x) - 1
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[j]


@njit(cache=True)
def _segment_of(sigma: float, starts: NDArray) -> int:
    idx = _bisect_right(starts, sigma) - 1
    return min(max(idx, 0), starts.shape[0] - 1)


@njit(cache=True)
def _chord(psi0: float, k0: float, k_rate: float, loc: float, nodes: NDArray,
           weights: NDArray) -> tuple[float, float]:
    """:meth:`Alignment._chord` of one point: in closed form at constant curvature, else the
    quadrature summed in NumPy's order for 12 terms (pairs of the first eight, then the
    rest), so that positions agree to round-off."""
    if k_rate == 0.0:
        half = 0.5 * k0 * loc
        chord = 2.0 * np.sin(half) / k0 if k0 != 0.0 else loc
        mid = psi0 - half
        return chord * np.sin(mid), chord * np.cos(mid)
    east, north = np.empty(12), np.empty(12)
    for g in range(12):
        node = 0.5 * loc * (nodes[g] + 1.0)
        w = 0.5 * loc * weights[g]
        psi = psi0 - (k0 * node + 0.5 * k_rate * node**2)
        east[g] = w * np.sin(psi)
        north[g] = w * np.cos(psi)
    return _sum12(east), _sum12(north)


@njit(cache=True)
def _sum12(a: NDArray) -> float:
    total = ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
    for g in range(8, 12):
        total += a[g]
    return total


@njit(cache=True)
def _sigma(si, grid, svals, offset, segments):
    """σ(s) of :meth:`TrackLine.sigma` at one arc length, and its segment."""
    last = grid.shape[0] - 1
    starts = segments[:, 0]
    if np.isnan(si):
        return np.nan, segments.shape[0] - 1
    if si < 0.0:
        j = _segment_of(0.0, starts)
        k_end = segments[j, 2] + (segments[j, 3] - segments[j, 2]) * (0.0 - starts[j]) \
            / segments[j, 1]
        sigma = si / (1.0 - k_end * offset)
    elif si > svals[last]:
        j = _segment_of(grid[last], starts)
        k_end = segments[j, 2] + (segments[j, 3] - segments[j, 2]) \
            * (grid[last] - starts[j]) / segments[j, 1]
        sigma = grid[last] + (si - svals[last]) / (1.0 - k_end * offset)
    else:
        sigma = _interp(si, svals, grid)
    return sigma, _segment_of(sigma, starts)


@njit(cache=True)
def _uniform_around(s, margin, grid, svals, offset, segments) -> bool:
    """Kernel of :meth:`TrackLine.uniform_around`."""
    low, high = s[0], s[0]
    for i in range(s.shape[0]):
        if np.isnan(s[i]):
            return False
        low, high = min(low, s[i]), max(high, s[i])
    low, high = low - margin, high + margin
    first = _sigma(low, grid, svals, offset, segments)[1]
    last = _sigma(high, grid, svals, offset, segments)[1]
    k, c = segments[first, 2], segments[first, 4]
    for j in range(first, last + 1):
        if segments[j, 2] != k or segments[j, 3] != k or segments[j, 4] != c \
                or segments[j, 5] != c:
            return False
    return True


@njit(cache=True)
def _frame_into(frame, i, psi, phi):
    """The canted frame T = H(ψ)·R_x(φ) of :meth:`TrackLine.frame` into ``frame[i]``;
    returns (sin ψ, cos ψ)."""
    sp, cp = np.sin(psi), np.cos(psi)
    c, sn = np.cos(phi), np.sin(phi)
    frame[i, 0, 0], frame[i, 0, 1], frame[i, 0, 2] = sp, -cp * c, -cp * sn
    frame[i, 1, 0], frame[i, 1, 1], frame[i, 1, 2] = cp, sp * c, sp * sn
    frame[i, 2, 0], frame[i, 2, 1], frame[i, 2, 2] = 0.0, -sn, c
    return sp, cp


@njit(cache=True)
def _point_on_segment(si, grid, svals, offset, segments):
    """σ(s) at one arc length located on its segment: (segment j, local abscissa, dκ/dσ,
    κ of the alignment, cant φ, azimuth ψ) by the formulas of :class:`Alignment`."""
    sigma, j = _sigma(si, grid, svals, offset, segments)
    length, k0, k1, c0, c1, psi0 = segments[j, 1:7]
    loc = sigma - segments[j, 0]
    k_rate = (k1 - k0) / length
    k = k0 + (k1 - k0) * loc / length
    phi = c0 + (c1 - c0) * loc / length
    psi = psi0 - (k0 * loc + 0.5 * k_rate * loc**2)
    return j, loc, k_rate, k, phi, psi


@njit(cache=True)
def _track_points(s, grid, svals, offset, segments, kappa, dkappa, phi, dphi, ddphi, frame,
                  position):
    """Kernel of :meth:`TrackLine.points`: the separate methods' formulas, written into the
    arrays of a :class:`TrackPoints`."""
    nodes, weights = _GAUSS_X, _GAUSS_W
    for i in range(s.shape[0]):
        j, loc, k_rate, k, phi[i], psi = _point_on_segment(s[i], grid, svals, offset,
                                                           segments)
        length, k0, c0, c1 = segments[j, 1], segments[j, 2], segments[j, 4], segments[j, 5]
        scale = 1.0 - k * offset
        kappa[i] = k / (1.0 - k * offset)
        dkappa[i] = k_rate / scale**3
        dphi[i] = (c1 - c0) / length / scale
        ddphi[i] = dphi[i] * scale * offset * dkappa[i]
        east, north = _chord(segments[j, 6], k0, k_rate, loc, nodes, weights)
        sp, cp = _frame_into(frame, i, psi, phi[i])
        position[i, 0] = segments[j, 7] + east + offset * -cp
        position[i, 1] = segments[j, 8] + north + offset * sp
        position[i, 2] = 0.0


@njit(cache=True)
def _track_frames(s, grid, svals, offset, segments, kappa, phi, frame):
    """κ, φ and T of :func:`_track_points` (the same operations), without the positions and
    rates."""
    for i in range(s.shape[0]):
        _, _, _, k, phi[i], psi = _point_on_segment(s[i], grid, svals, offset, segments)
        kappa[i] = k / (1.0 - k * offset)
        _frame_into(frame, i, psi, phi[i])


@njit(cache=True)
def _uniform_frames(s, margin, grid, svals, offset, segments, kappa, phi, frame):
    """Kernel of :meth:`TrackLine.uniform_frames`: :func:`_uniform_around`, then (if it
    holds) :func:`_track_frames`; whether it held."""
    if not _uniform_around(s, margin, grid, svals, offset, segments):
        return False
    _track_frames(s, grid, svals, offset, segments, kappa, phi, frame)
    return True
