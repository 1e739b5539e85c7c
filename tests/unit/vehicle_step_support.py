"""Shared by the vehicle step tests: a check that two steps' results are equal bit for
bit, the three vehicles and rail motions of the batch and warm-step tests, and a line of
tangents, clothoids and arcs."""

from __future__ import annotations

import dataclasses

import numpy as np

from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.state import VehicleState, WheelForces
from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent

SPEED = 120 / 3.6
FALL = range(12, 15)  # steps with the rail under vehicle 0's wheel 1 falling away at 6 g


def transition_line():
    """A track line of tangents, clothoids and 750 m arcs in turn (cant 0.105 rad on the
    arcs), the same curvature coming back on a later arc, 0.75 m right of its axis."""
    r = 1.0 / 750.0
    return Alignment([Tangent(40.0), Clothoid(50.0, 0.0, r, 0.0, 0.105), Arc(60.0, r, 0.105),
                      Clothoid(50.0, r, 0.0, 0.105, 0.0), Tangent(30.0),
                      Clothoid(40.0, 0.0, r, 0.0, 0.105), Arc(80.0, r, 0.105)],
                     azimuth0=0.3).track(-0.75)


def three_vehicles() -> list[VehicleModel]:
    """Two rigid-contact vehicles and one with Hertz contact, 30 m apart, on the paper
    bridge's curve."""
    bridge = BridgeParameters.paper()
    line = Alignment.circular(bridge.radius, 3000.0, cant=bridge.cant).track(0.0)
    params = VehicleParameters.load("pioneer")
    return [VehicleModel(params, line, SPEED, 40.0, contact="rigid"),
            VehicleModel(params, line, SPEED, 70.0, contact="rigid"),
            VehicleModel(params, line, SPEED, 100.0, contact="hertz")]


def fleet_rails(t: float, n: int, variant: int) -> np.ndarray:
    """Rail motion under the 24 wheels of :func:`three_vehicles` at step n ending at t [s],
    columns (u_y, u_z, v_y, v_z, a_y, a_z, v_x, θ), a wave reaching the wheels one by one
    (``variant`` shifts it, as an iteration would); in ``FALL`` the rail under wheel 1 of
    vehicle 0 drops away at 60 m/s²."""
    k = np.arange(24)
    phase = np.maximum(t - 0.004 * k, 0.0) + 1e-3 * variant
    rails = np.column_stack([
        2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase),
        8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase),
        -3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase),
        1e-4 * np.sin(20 * phase), 3e-6 * np.cos(25 * phase)])
    if n >= FALL[0]:
        fall = (min(n, FALL[-1]) - FALL[0] + 1) * 2e-3
        rails[0, 1] -= 30.0 * fall**2
        if n in FALL:
            rails[0, 3] -= 60.0 * fall
            rails[0, 5] -= 60.0
    return rails


def own_step(model: VehicleModel, state: VehicleState, h: float, rails: np.ndarray, m: int,
             acc: np.ndarray, **options) -> tuple[VehicleState, WheelForces]:
    """Vehicle m's own ``VehicleModel.step`` under its rows of ``rails``."""
    r = rails[8 * m:8 * m + 8]
    rail = RailKinematics(r[:, 0:2], r[:, 2:4], r[:, 4:6], r[:, 6], r[:, 7])
    return model.step(state, h, rail, acc, **options)


def assert_same_step(got: tuple[VehicleState, WheelForces],
                     want: tuple[VehicleState, WheelForces]) -> None:
    """``(state, wheel forces)`` equal field by field: arrays of the same type, dtype and
    values (``assert_array_equal``, no tolerance), C-contiguous; other fields equal and of
    the same type."""
    for value, expected in zip(got, want, strict=True):
        assert type(value) is type(expected)
        for field in dataclasses.fields(expected):
            a, b = getattr(value, field.name), getattr(expected, field.name)
            if isinstance(b, np.ndarray):
                assert type(a) is np.ndarray and a.dtype == b.dtype, field.name
                assert a.flags.c_contiguous, field.name
                np.testing.assert_array_equal(a, b, err_msg=field.name, strict=True)
            else:
                assert a == b and type(a) is type(b), field.name
