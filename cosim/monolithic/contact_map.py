"""Where each vehicle's wheels meet the bridge: bridge arc lengths and on-bridge flags.

Each vehicle runs on its own track line, whose arc length has its own origin; the bridge
measures arc length along each track from the bridge start (``docs/interface.md``). The map
holds, per vehicle, the stretch ``[s_start, s_end]`` of its line that lies on the bridge and
turns the vehicle's wheel points into the bridge's contact points (slots ``8m .. 8m + 7`` for
vehicle m, as the master's connection table of the train does).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.contact_data import ContactPoints
from vehicle_fmu.model import VehicleModel, arc_lengths

__all__ = ["BridgeContactMap", "WheelSet"]


@dataclass(frozen=True)
class WheelSet:
    """The contact points of all wheels at one instant.

    Attributes
    ----------
    points
        All wheels in vehicle order (vehicle m holds ``slots[m]``), arc lengths from the
        bridge start, ``active`` where the wheel is on the bridge, shape (n,).
    slots
        One slice per vehicle into the n points.
    """

    points: ContactPoints
    slots: tuple[slice, ...]

    @property
    def active(self) -> NDArray:
        """On-bridge flags, shape (n,)."""
        return self.points.active

    def of_vehicle(self, m: int) -> ContactPoints:
        """Vehicle m's wheels."""
        p, sl = self.points, self.slots[m]  # slices of checked arrays
        return ContactPoints.trusted(p.track[sl], p.s[sl], p.v[sl], p.y[sl], p.active[sl])


class BridgeContactMap:
    """Bridge stretch of each vehicle's track line.

    Parameters
    ----------
    vehicles
        The vehicles.
    spans
        Per vehicle ``(s_start, s_end)`` [m]: arc lengths along its track line of the bridge
        start and end. ``None``: every line has its origin at the bridge start and the bridge
        end at reference arc length ``bridge_length`` (``s_end = line.s(bridge_length)``).
    bridge_length
        Deck length along the reference axis [m], used when ``spans`` is None.
    """

    def __init__(self, vehicles: Sequence[VehicleModel],
                 spans: Sequence[tuple[float, float]] | None = None,
                 bridge_length: float | None = None) -> None:
        if spans is None:
            if bridge_length is None:
                spans = [(0.0, -np.inf)] * len(vehicles)  # nothing is on a missing bridge
            else:
                spans = [(0.0, float(v.track.s(bridge_length))) for v in vehicles]
        if len(spans) != len(vehicles):
            raise ValueError(f"need one bridge span per vehicle: {len(spans)} spans for "
                             f"{len(vehicles)} vehicles")
        self.vehicles = list(vehicles)
        self.spans = np.array(spans, dtype=float).reshape(len(vehicles), 2)
        sizes = [v.n_wheels for v in self.vehicles]
        ends = np.cumsum([0, *sizes])
        self.slots = tuple(slice(int(a), int(b)) for a, b in itertools.pairwise(ends))
        self._train = _TrainPoints.of(self.vehicles, self.spans)

    @property
    def n_points(self) -> int:
        """Number of wheels of all vehicles."""
        return self.slots[-1].stop if self.slots else 0

    def at(self, t: float) -> WheelSet:
        """All wheels' contact points at time ``t`` [s]."""
        if self._train is not None:
            return WheelSet(self._train.at(t), self.slots)
        parts = []
        for v, (start, end) in zip(self.vehicles, self.spans, strict=True):
            p = v.wheel_points(t)  # checked arrays (int64, float64, bool; shape (n,))
            on = (p.s >= start) & (p.s <= end)
            parts.append((p.track, p.s - start, p.v, p.y, on))
        if not parts:
            empty = np.zeros(0)
            return WheelSet(ContactPoints(empty, empty, empty, empty, empty), self.slots)
        # concatenations of such arrays are such arrays: nothing to check again
        columns = zip(*parts, strict=True)
        joined = ContactPoints.trusted(*(np.concatenate(column) for column in columns))
        return WheelSet(joined, self.slots)


class _TrainPoints:
    """The wheel points of vehicles that all use :meth:`VehicleModel.wheel_points`, for all
    of them at once: per wheel its vehicle's ``s_front0`` and speed, its offset and the
    bridge stretch of its line, so that one instant is a few operations on (n,) arrays
    instead of one call a vehicle. Each arc length is formed by the function
    ``wheel_points`` forms it with (:func:`~vehicle_fmu.model.arc_lengths`), so the points
    are the same bit for bit. The vehicles'
    start positions and speeds are read when the map is built (a model keeps them)."""

    def __init__(self, vehicles: Sequence[VehicleModel], spans: NDArray) -> None:
        points = [v.wheel_points(0.0) for v in vehicles]
        counts = [len(p) for p in points]
        self.s_front0 = np.repeat([v.s_front0 for v in vehicles], counts)
        self.speed = np.repeat([v.speed for v in vehicles], counts)
        self.offset = np.concatenate([v.wheel_offsets for v in vehicles])
        self.start = np.repeat(spans[:, 0], counts)
        self.end = np.repeat(spans[:, 1], counts)
        self.track, self.v, self.y = (np.concatenate([getattr(p, name) for p in points])
                                      for name in ("track", "v", "y"))

    @classmethod
    def of(cls, vehicles: Sequence[VehicleModel], spans: NDArray) -> _TrainPoints | None:
        """The train's points, or None when a vehicle's ``wheel_points`` or
        ``wheel_offsets`` is not :class:`VehicleModel`'s (replaced on the instance or in a
        subclass). Decided when the map is built."""
        if not vehicles or any(not isinstance(v, VehicleModel) or any(
                name in vars(v) or getattr(type(v), name) is not getattr(VehicleModel, name)
                for name in ("wheel_points", "wheel_offsets")) for v in vehicles):
            return None
        return cls(vehicles, spans)

    def at(self, t: float) -> ContactPoints:
        """All wheels' points at time ``t`` [s], arc lengths from the bridge start."""
        s = arc_lengths(self.s_front0, self.speed, t, self.offset)
        on = (s >= self.start) & (s <= self.end)
        return ContactPoints.trusted(self.track.copy(), s - self.start, self.v.copy(),
                                     self.y.copy(), on)
