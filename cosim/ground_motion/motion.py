"""Three-component ground motion on a common time grid, evaluated at any time.

A :class:`GroundMotion` holds the free-field ground acceleration in the global frame G
(east, north, up) [m/s²] sampled at τ_k = k·dt of the earthquake's own clock, and the start
time t_eq of the earthquake on the analysis clock: the acceleration at analysis time t is the
record at τ = t − t_eq, zero before the start and after the end of the record. Between samples
it is interpolated linearly. Processing methods return new objects; a motion is never changed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from cosim.errors import RecordError
from cosim.ground_motion import processing
from cosim.ground_motion.at2 import AccelerationRecord, read_at2
from cosim.ground_motion.axes import to_bridge_axes
from cosim.ground_motion.components import ComponentOrientation, orientation_from_label

COMPONENT_NAMES = ("east", "north", "up")
"""Column order of :attr:`GroundMotion.acceleration_enu`."""


#: Largest departure [°] of two component directions from perpendicular: recorded
#: components are perpendicular; directions closer than this would amplify the motion when
#: it is resolved into E, N, Up (two horizontals 1° apart: up to 80 times)
MAX_SKEW_DEG = 10.0


def _check_perpendicular(records: Sequence[AccelerationRecord], basis: np.ndarray) -> None:
    """Refuse component directions that are not perpendicular to within
    :data:`MAX_SKEW_DEG`, naming the two records and their angle."""
    for i in range(3):
        for j in range(i + 1, 3):
            cosine = float(np.clip(basis[i] @ basis[j], -1.0, 1.0))
            angle = float(np.degrees(np.arccos(cosine)))
            if abs(angle - 90.0) > MAX_SKEW_DEG:
                raise RecordError(
                    str(records[j].path),
                    f"its direction is {angle:.3g}° from that of {records[i].path.name}; the "
                    f"components must be perpendicular (within {MAX_SKEW_DEG:g}°) to span E, "
                    "N, Up: give each component's azimuth or vertical sense explicitly")


@dataclass(frozen=True)
class GroundMotion:
    """Free-field ground acceleration in G on a uniform grid.

    Attributes
    ----------
    dt_s
        Sampling interval [s].
    acceleration_enu
        Samples (east, north, up) [m/s²], shape (n, 3); row k at earthquake time k·dt_s.
    label
        Name of the motion for outputs (includes ``"SYNTHETIC"`` for synthetic motions).
    sources
        Source of each column (file names, or the generator and its seed), length 3.
    synthetic
        True for a generated motion; every output derived from it must say so.
    start_time_s
        Earthquake start on the analysis clock [s]; zero acceleration before it.
    scale
        Scaling factor already applied to the samples (for the record of outputs).
    component_scale
        Factors already applied to the east, north and up components on top of ``scale``
        (−1 turns a component's sign, 0 leaves it out); (1, 1, 1) when none were.
    processing_log
        The processing steps applied, in order (for the record of outputs).
    """

    dt_s: float
    acceleration_enu: np.ndarray = field(repr=False)
    label: str
    sources: tuple[str, str, str]
    synthetic: bool = False
    start_time_s: float = 0.0
    scale: float = 1.0
    processing_log: tuple[str, ...] = ()
    component_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        acc = np.asarray(self.acceleration_enu, dtype=float)
        if acc.ndim != 2 or acc.shape[1] != 3 or acc.shape[0] < 2:
            raise ValueError(f"acceleration_enu must have shape (n >= 2, 3), not {acc.shape}")
        if not np.all(np.isfinite(acc)):
            raise ValueError("acceleration_enu holds NaN or infinite values")
        if not (np.isfinite(self.dt_s) and self.dt_s > 0):
            raise ValueError(f"dt_s must be positive, not {self.dt_s}")
        acc = acc.copy()
        acc.setflags(write=False)
        object.__setattr__(self, "acceleration_enu", acc)
        object.__setattr__(self, "sources", tuple(self.sources))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_records(
        cls,
        records: Sequence[AccelerationRecord],
        orientations: Sequence[ComponentOrientation | None] | None = None,
        label: str | None = None,
    ) -> GroundMotion:
        """Combine three recorded components into east, north, up.

        Parameters
        ----------
        records
            Three components with the same DT; each is projected by its orientation, so any
            three independent directions work (e.g. 090/180/DWN, or two rotated horizontals).
        orientations
            Positive sense of each record; ``None`` entries (or no list) are read from the
            PEER component label of the header or file name (see
            :mod:`cosim.ground_motion.components`).
        label
            Name of the motion; by default the event line of the first record.

        Raises
        ------
        RecordError
            Different sampling intervals, components of different recordings (PEER headers
            naming another event, date or station), an orientation that cannot be
            determined, or directions that are not perpendicular (:data:`MAX_SKEW_DEG`).
        """
        if len(records) != 3:
            raise ValueError(f"a ground motion needs three components, got {len(records)}")
        orientations = list(orientations or [None] * 3)
        directions = []
        for record, orientation in zip(records, orientations, strict=True):
            if orientation is None:
                orientation = orientation_from_label(record.component) or orientation_from_label(
                    record.path.stem
                )
            if orientation is None:
                raise RecordError(
                    str(record.path),
                    f"cannot tell the direction of component {record.component!r}; "
                    "give its azimuth or vertical sense explicitly",
                    2,
                )
            directions.append(orientation.direction_enu)
            if not np.isclose(record.dt_s, records[0].dt_s, rtol=1e-9, atol=0.0):
                raise RecordError(
                    str(record.path),
                    f"DT {record.dt_s:g} s differs from {records[0].dt_s:g} s of "
                    f"{records[0].path.name}",
                    4,
                )
        _check_one_recording(records)
        basis = np.array(directions)  # row i: direction of record i in G
        _check_perpendicular(records, basis)
        n = max(r.npts for r in records)
        samples = np.zeros((n, 3))
        for i, record in enumerate(records):
            samples[: record.npts, i] = record.acceleration_mps2
        # a_record_i = d_i · a_enu  =>  a_enu = basis^-1 a_record
        acc_enu = np.linalg.solve(basis, samples.T).T
        return cls(
            dt_s=records[0].dt_s,
            acceleration_enu=acc_enu,
            label=label or _event_name(records[0]),
            sources=tuple(r.path.name for r in records),
            synthetic=False,
        )

    @classmethod
    def from_files(
        cls,
        paths: Sequence[str | Path],
        orientations: Sequence[ComponentOrientation | None] | None = None,
        label: str | None = None,
    ) -> GroundMotion:
        """Read three AT2 files (checked by :func:`read_at2`) and combine them."""
        return cls.from_records([read_at2(p) for p in paths], orientations, label)

    # ------------------------------------------------------------------ properties
    @property
    def npts(self) -> int:
        """Number of samples."""
        return int(self.acceleration_enu.shape[0])

    @property
    def duration_s(self) -> float:
        """Length of the record, (n − 1)·dt [s]."""
        return (self.npts - 1) * self.dt_s

    @property
    def times_s(self) -> np.ndarray:
        """Analysis times of the samples, start_time_s + k·dt_s [s], shape (n,)."""
        return self.start_time_s + np.arange(self.npts) * self.dt_s

    @property
    def display_label(self) -> str:
        """The label, prefixed with ``"SYNTHETIC"`` for a synthetic motion and followed by
        the scale factor when it is not 1 (``"…, scaled ×2"``), so that motions differing
        only in their scale are told apart on figures and in summaries."""
        label = self.label
        if self.synthetic and "SYNTHETIC" not in label.upper():
            label = f"SYNTHETIC {label}"
        if self.scale != 1.0:
            label = f"{label}, scaled ×{self.scale:g}"
        if tuple(self.component_scale) != (1.0, 1.0, 1.0):
            factors = ", ".join(f"{f:g}" for f in self.component_scale)
            label = f"{label}, components ×({factors})"
        return label

    def metadata(self) -> dict[str, object]:
        """What every output derived from this motion records about it (plain types)."""
        return {
            "label": self.display_label,
            "synthetic": self.synthetic,
            "sources": list(self.sources),
            "dt_s": self.dt_s,
            "npts": self.npts,
            "start_time_s": self.start_time_s,
            "scale": self.scale,
            "component_scale": list(self.component_scale),
            "processing": list(self.processing_log),
        }

    # ------------------------------------------------------------------ evaluation
    def sample(self, times_s: np.ndarray | Sequence[float]) -> np.ndarray:
        """Acceleration at analysis times (vectorised).

        Parameters
        ----------
        times_s
            Analysis times [s], shape (m,).

        Returns
        -------
        numpy.ndarray
            (east, north, up) [m/s²], shape (m, 3); linear between samples, zero before
            ``start_time_s`` and after the last sample.
        """
        tau = (np.asarray(times_s, dtype=float) - self.start_time_s) / self.dt_s
        # Times within 1e-9 of a sample of the end points count as on the record (round-off).
        inside = (tau >= -1e-9) & (tau <= self.npts - 1 + 1e-9)
        tau = np.clip(tau, 0.0, self.npts - 1)
        k0 = np.minimum(np.floor(tau).astype(np.int64), self.npts - 2)
        w = (tau - k0)[:, None]
        acc = self.acceleration_enu
        values = (1.0 - w) * acc[k0] + w * acc[k0 + 1]
        values[~inside] = 0.0
        return values

    def acceleration(self, time_s: float) -> np.ndarray:
        """Acceleration (east, north, up) [m/s²] at one analysis time, shape (3,).

        :meth:`sample` of one time, bit for bit, in scalar arithmetic (the solvers ask for
        one time every step: about 5 µs against 25 µs through the vectorised path).
        """
        n = self.npts
        tau = (float(time_s) - self.start_time_s) / self.dt_s
        if not -1e-9 <= tau <= n - 1 + 1e-9:
            return np.zeros(3)
        tau = min(max(tau, 0.0), n - 1.0)
        k0 = min(math.floor(tau), n - 2)
        w = tau - k0
        acc = self.acceleration_enu
        return (1.0 - w) * acc[k0] + w * acc[k0 + 1]

    def sample_on_bridge_axes(
        self, times_s: np.ndarray | Sequence[float], azimuth_rad: float
    ) -> np.ndarray:
        """:meth:`sample` projected on the axes of a line at azimuth ψ [rad]: (longitudinal,
        transverse-left, vertical) [m/s²], shape (m, 3)."""
        return to_bridge_axes(self.sample(times_s), azimuth_rad)

    def on_bridge_axes(self, azimuth_rad: float) -> np.ndarray:
        """Samples on the axes of a line at azimuth ψ: (longitudinal, transverse-left,
        vertical) [m/s²], shape (n, 3) (see :mod:`cosim.ground_motion.axes`)."""
        return to_bridge_axes(self.acceleration_enu, azimuth_rad)

    # ------------------------------------------------------------------ processing
    def _derived(self, acc: np.ndarray, step: str, **changes: object) -> GroundMotion:
        return dataclasses.replace(
            self,
            acceleration_enu=acc,
            processing_log=(*self.processing_log, step),
            **changes,
        )

    def baseline_corrected(
        self, order: int = 1, target: processing.BaselineTarget = "acceleration"
    ) -> GroundMotion:
        """Polynomial baseline correction (see :func:`processing.baseline_correct`)."""
        acc = processing.baseline_correct(self.acceleration_enu, self.dt_s, order, target)
        return self._derived(acc, f"baseline correction, degree {order} on {target}")

    def bandpassed(
        self, low_hz: float | None, high_hz: float | None, order: int = 4
    ) -> GroundMotion:
        """Zero-phase Butterworth band-pass (see :func:`processing.bandpass`)."""
        acc = processing.bandpass(self.acceleration_enu, self.dt_s, low_hz, high_hz, order)
        return self._derived(acc, f"zero-phase Butterworth order {order}, {low_hz}-{high_hz} Hz")

    def resampled(
        self, step_s: float, method: Literal["linear", "polyphase"] = "linear"
    ) -> GroundMotion:
        """Motion resampled to the grid k·step_s (see :func:`processing.resample`)."""
        acc = processing.resample(self.acceleration_enu, self.dt_s, step_s, method)
        return self._derived(acc, f"resampled to {step_s:g} s ({method})", dt_s=step_s)

    def scaled(self, factor: float) -> GroundMotion:
        """All three components multiplied by ``factor``."""
        if not np.isfinite(factor):
            raise ValueError(f"scale factor must be finite, not {factor}")
        return self._derived(
            self.acceleration_enu * factor, f"scaled by {factor:g}", scale=self.scale * factor
        )

    def scaled_components(self, factors: Sequence[float]) -> GroundMotion:
        """The east, north and up components multiplied by ``factors`` (three finite
        numbers; −1 turns a component's sign, 0 leaves it out)."""
        values = tuple(float(f) for f in factors)
        if len(values) != 3 or not all(np.isfinite(values)):
            raise ValueError(f"component factors must be three finite numbers, not {factors}")
        combined = tuple(a * b for a, b in zip(self.component_scale, values, strict=True))
        text = ", ".join(f"{f:g}" for f in values)
        return self._derived(self.acceleration_enu * np.array(values),
                             f"components scaled by ({text})", component_scale=combined)

    def starting_at(self, start_time_s: float) -> GroundMotion:
        """The same motion starting at analysis time ``start_time_s`` [s]."""
        return dataclasses.replace(self, start_time_s=float(start_time_s))

    def component(self, name: str) -> np.ndarray:
        """Samples of one component, ``"east"``, ``"north"`` or ``"up"`` [m/s²], shape (n,)."""
        return self.acceleration_enu[:, COMPONENT_NAMES.index(name)]


def _event_name(record: AccelerationRecord) -> str:
    """Header line 2 without its component field (``"Managua Nicaragua-02, ..., Managua ESSO"``)."""
    fields = [f.strip() for f in record.event.split(",")]
    if len(fields) > 1 and fields[-1] == record.component:
        fields = fields[:-1]
    return ", ".join(fields) or record.path.stem


def _check_one_recording(records: Sequence[AccelerationRecord]) -> None:
    """Refuse components of different recordings (the mainshock's east–west with the
    aftershock's vertical would run as one motion under the first one's name): their PEER
    header lines 2 (event, date, station, component) name other events, dates or stations.
    Headers of fewer than three fields are not compared."""
    if any(r.event.count(",") < 2 for r in records):
        return
    names = [_event_name(r) for r in records]
    for record, name in zip(records[1:], names[1:], strict=True):
        if name != names[0]:
            raise RecordError(str(record.path),
                              f"component of another recording: {name!r}, not {names[0]!r} "
                              f"of {records[0].path.name}", 2)
