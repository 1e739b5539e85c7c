"""A check shared by the vehicle step tests: two steps' results equal bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np

from vehicle_fmu.state import VehicleState, WheelForces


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
