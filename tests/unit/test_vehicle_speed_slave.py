"""The vehicle slave's cheaper Python around the physics: contact data built without
conversions where there is nothing to convert, the per-instant outputs prepared once per end
time, the rail input rearranged without temporaries.

References: the contact-data constructor's conversion written out (``np.asarray(x, dtype)
.reshape(n)``), and the physics model stepped directly with the rail motion formed as the
interface defines it (the inputs of the wheels on the bridge, zero for the others). The
comparisons are exact: the same values pass through the same floating-point operations.
"""

from __future__ import annotations

import numpy as np
import pytest
from pythonfmu import Fmi2Slave

from vehicle_fmu.contact_data import ContactPoints, RailKinematics
from vehicle_fmu.cosim_vehicle_slave import CosimVehicle

H = 5e-3
_DTYPES = {"track": np.int64, "s": np.float64, "v": np.float64, "y": np.float64,
           "active": np.bool_}


def _converted(value, dtype, n: int) -> np.ndarray:
    return np.asarray(value, dtype=dtype).reshape(n)


@pytest.mark.parametrize("case", ["arrays", "lists", "float32 and int32", "column",
                                  "one point", "integer arc lengths"])
def test_contact_points_fields_are_the_converted_arguments(case):
    """Whatever the arguments, every field is the argument converted to its dtype and shape
    (n,); arguments that already are such arrays are kept as they are (no copy)."""
    rng = np.random.default_rng(4)
    n = 1 if case == "one point" else 6
    args = {"track": rng.integers(1, 3, n), "s": rng.normal(size=n), "v": rng.normal(size=n),
            "y": rng.normal(size=n), "active": rng.integers(0, 2, n).astype(bool)}
    if case == "lists":
        args = {k: v.tolist() for k, v in args.items()}
    elif case == "float32 and int32":
        args = {k: v.astype(np.int32 if k == "track" else np.float32) if k != "active"
                else v for k, v in args.items()}
    elif case == "column":
        args = {k: v.reshape(n, 1) for k, v in args.items()}
    elif case == "one point":
        args = {k: v[0] for k, v in args.items()}
    elif case == "integer arc lengths":
        args["s"] = rng.integers(-50, 50, n)
        args["active"] = rng.integers(0, 2, n)
    points = ContactPoints(**args)
    assert len(points) == n
    for name, dtype in _DTYPES.items():
        field, want = getattr(points, name), _converted(args[name], dtype, n)
        assert field.dtype == want.dtype and field.shape == want.shape == (n,)
        np.testing.assert_array_equal(field, want)
        if case == "arrays":
            assert field is args[name]


def test_trusted_constructors_equal_the_validating_ones():
    """``ContactPoints.trusted`` and ``RailKinematics.trusted`` on arrays of the right dtypes
    and shapes make objects equal, field by field, to the constructors' (and of the same
    classes, frozen like them)."""
    rng = np.random.default_rng(5)
    n = 8
    fields = (rng.integers(1, 3, n), rng.normal(size=n), rng.normal(size=n),
              rng.normal(size=n), rng.integers(0, 2, n).astype(bool))
    for made, want in ((ContactPoints.trusted(*fields), ContactPoints(*fields)),
                       (RailKinematics.trusted(*(rng.normal(size=(n, 2)) for _ in range(3))),
                        None)):
        if want is None:
            want = RailKinematics(made.u, made.v, made.a)
        assert type(made) is type(want) and len(made) == len(want) == n
        for name in want.__dataclass_fields__:
            mine, ref = getattr(made, name), getattr(want, name)
            assert mine.dtype == ref.dtype and mine.shape == ref.shape
            np.testing.assert_array_equal(mine, ref)
        with pytest.raises(AttributeError):
            made.s = None


def _refs(slave: Fmi2Slave, kind: str, causality: str) -> list[int]:
    return [v.value_reference for v in slave.vars.values()
            if type(v).__name__ == kind and v.causality.name == causality]


@pytest.mark.parametrize("s_front0", [-30.0, 4.3, 40.0])
def test_slave_steps_equal_the_model_stepped_directly(s_front0):
    """Off the bridge, entering it (wheelsets one by one) and on it, with random rail
    inputs and ground accelerations, three iterations per macro step with restores: every
    output read through pythonfmu's getters equals the model's step with the rail motion of
    the wheels on the bridge, the contact points' arc lengths from the bridge start, the
    tracks, the on-bridge flags and the monitors of the new state."""
    slave = CosimVehicle(instance_name="v")
    slave.s_front0 = s_front0
    slave.exit_initialization_mode()
    model, state = slave._model, slave._state
    s_start, s_end = slave._bridge_span
    by_name = {v.name: v.value_reference for v in slave.vars.values()}
    rail_vrs = [by_name[f"wheel[{k}].{q}"] for k in range(1, 9)
                for q in ("uy", "uz", "vy", "vz", "ay", "az")]
    ground_vrs = [by_name[f"ground.{q}"] for q in ("a_east", "a_north", "a_up")]
    rng = np.random.default_rng(6)
    entered = set()
    for n in range(12):
        saved = slave._get_fmu_state()
        points = model.wheel_points((n + 1) * H)
        on = (points.s >= s_start) & (points.s <= s_end)
        entered.add(int(on.sum()))
        for it in range(3):
            if it:
                slave._set_fmu_state(saved)
            rail = 1e-4 * rng.normal(size=(8, 6))
            ground = rng.normal(size=3)
            slave.set_real(rail_vrs + ground_vrs, [float(x) for x in [*rail.ravel(), *ground]])
            assert slave.do_step(n * H, H)
            on_rail = np.where(on[:, None], rail, 0.0)
            kinematics = RailKinematics(on_rail[:, 0:2].copy(), on_rail[:, 2:4].copy(),
                                        on_rail[:, 4:6].copy())
            new, wheel = model.step(state, H, kinematics, ground)
            z = slave._car_z
            floor = wheel.floor_acceleration
            want = {(k, q): value for k in range(8) for q, value in zip(
                ("s", "v", "y", "Fx", "Fy", "Fz"),
                (points.s[k] - s_start, points.v[k], points.y[k], *wheel.force[k]),
                strict=True)}
            got = dict(zip(want, Fmi2Slave.get_real(slave, [
                by_name[f"wheel[{k + 1}].{q}"] for k, q in want]), strict=True))
            assert got == {key: float(value) for key, value in want.items()}
            monitors = ["body.z", "body.az", "floor.ay", "floor.az"] + [
                f"floor[{p}].{q}" for p in (1, 2, 3) for q in ("ay", "az")]
            assert Fmi2Slave.get_real(slave, [by_name[m] for m in monitors]) == [
                float(new.q[z]), float(new.qdd[z]), *map(float, floor[1]),
                *map(float, floor.ravel())]
            assert Fmi2Slave.get_integer(slave, _refs(slave, "Integer", "output")) == [
                int(x) for x in points.track]
            assert Fmi2Slave.get_boolean(slave, _refs(slave, "Boolean", "output")) == [
                bool(x) for x in on]
        state = new
    if s_front0 == 4.3:
        assert len(entered) > 1  # the steps crossed instants with different wheels on


def test_published_wheel_points_are_the_wheel_points():
    """``VehicleModel.published_wheel_points`` (one compiled call) against
    ``wheel_points`` and the comparisons written out, exactly: the arc lengths from the
    origin, the speeds and lateral positions, which wheels lie in the span (both ends
    included: the span's ends are put on a wheel's arc length) and how many; the tracks."""
    slave = CosimVehicle(instance_name="v")
    slave.exit_initialization_mode()
    model = slave._model
    origin = 123.456
    for t in np.linspace(0.0, 9.0, 61):
        points = model.wheel_points(t)
        for span in ((points.s[5], points.s[2]), (points.s[0], 1e9), (-1e9, points.s[7]),
                     (points.s[7] + 1.0, points.s[7] + 2.0)):
            outputs, within, count = model.published_wheel_points(t, origin, span)
            assert np.array_equal(outputs[:, 0], points.s - origin)
            assert np.array_equal(outputs[:, 1], points.v)
            assert np.array_equal(outputs[:, 2], points.y)
            expected = (points.s >= span[0]) & (points.s <= span[1])
            assert np.array_equal(within, expected) and count == expected.sum()
            assert within.dtype == np.bool_
    assert np.array_equal(model.wheel_tracks, points.track)
