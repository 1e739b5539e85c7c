"""The bridge contact map: the train's wheel points formed for all vehicles at once are
those of each vehicle's own ``wheel_points``, bit for bit; a vehicle whose
``wheel_points`` is replaced makes the map call every vehicle's own."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.monolithic.contact_map import BridgeContactMap
from tests.unit.vehicle_step_support import three_vehicles
from vehicle_fmu.contact_data import ContactPoints
from vehicle_fmu.model import VehicleModel

SPANS = [(45.0, 160.0), (45.0, 160.0), (44.0, 159.0)]
"""Bridge stretches [m] of the three vehicles' line (the third a metre behind, as a line
with another origin would be)."""


def _per_vehicle(vehicles, spans, t: float) -> ContactPoints:
    """The points as the map formed them one vehicle at a time."""
    parts = []
    for v, (start, end) in zip(vehicles, spans, strict=True):
        p = v.wheel_points(t)
        parts.append((p.track, p.s - start, p.v, p.y, (p.s >= start) & (p.s <= end)))
    return ContactPoints(*(np.concatenate(column) for column in zip(*parts, strict=True)))


@pytest.mark.parametrize("t", [0.0, 0.123, 0.405, 1.0 / 3.0, 2.5, 7.77])
def test_train_points_equal_each_vehicles_own(t):
    vehicles = three_vehicles()
    got = BridgeContactMap(vehicles, SPANS).at(t)
    want = _per_vehicle(vehicles, SPANS, t)
    assert got.slots == (slice(0, 8), slice(8, 16), slice(16, 24))
    for name in ("track", "s", "v", "y", "active"):
        a, b = getattr(got.points, name), getattr(want, name)
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    assert (0 < got.active.sum() < 24) == (t < 7.0)  # some wheels on, some off the bridge


def test_each_instant_has_arrays_of_its_own():
    """Writing into one instant's points leaves the next instant's as they are."""
    contacts = BridgeContactMap(three_vehicles(), SPANS)
    first = contacts.at(0.5).points
    for name in ("track", "s", "v", "y", "active"):
        getattr(first, name)[:] = 0
    again = contacts.at(0.5).points
    np.testing.assert_array_equal(again.v, np.full(24, three_vehicles()[0].speed))
    assert again.track.min() == 1 and np.all(np.abs(again.y) > 0.5)


def test_wheel_offsets_are_those_of_the_wheel_points():
    v = three_vehicles()[0]
    np.testing.assert_array_equal(v.wheel_points(0.7).s, v.s_front0 + v.speed * 0.7
                                  - v.wheel_offsets)
    assert np.all(np.diff(v.wheel_offsets) >= 0.0) and v.wheel_offsets[0] > 0.0


class _Shifted(VehicleModel):
    """A vehicle whose contact points lie 0.5 m ahead of the model's."""

    def wheel_points(self, t: float) -> ContactPoints:
        p = super().wheel_points(t)
        return ContactPoints(p.track, p.s + 0.5, p.v, p.y, p.active)


class _Offset(VehicleModel):
    """A vehicle whose wheel offsets are declared 0.5 m larger (its points are the model's:
    a map that took the offsets for the points would be wrong)."""

    @property
    def wheel_offsets(self):
        return super().wheel_offsets + 0.5


def _shifted_instance(v: VehicleModel) -> VehicleModel:
    own = v.wheel_points

    def shifted(t: float) -> ContactPoints:
        p = own(t)
        return ContactPoints(p.track, p.s + 0.5, p.v, p.y, p.active)

    v.wheel_points = shifted
    return v


@pytest.mark.parametrize("replace", ["subclass", "instance", "offsets"])
def test_a_replaced_wheel_points_is_called(replace):
    plain = three_vehicles()
    v = plain[1]
    if replace == "instance":
        odd = _shifted_instance(three_vehicles()[1])
    else:
        odd = (_Shifted if replace == "subclass" else _Offset)(v.params, v.track, v.speed,
                                                                v.s_front0)
    vehicles = [plain[0], odd, plain[2]]
    got = BridgeContactMap(vehicles, SPANS).at(1.2).points
    np.testing.assert_array_equal(got.s, _per_vehicle(vehicles, SPANS, 1.2).s)
    shift = 0.0 if replace == "offsets" else 0.5
    np.testing.assert_array_equal(got.s[8:16], (v.wheel_points(1.2).s + shift) - 45.0)
