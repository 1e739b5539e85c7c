"""Physical constants and unit conversions used by the ground-motion package."""

from __future__ import annotations

STANDARD_GRAVITY_MPS2 = 9.80665
"""Standard acceleration of gravity g [m/s²] (CGPM 1901), used to convert records in g."""

ABSURD_ACCELERATION_G = 5.0
"""Largest ground acceleration accepted in a record [g]; larger values mark a corrupt file."""


def g_to_mps2(value_g: float) -> float:
    """Convert an acceleration from units of g to m/s²."""
    return value_g * STANDARD_GRAVITY_MPS2


def mps2_to_g(value_mps2: float) -> float:
    """Convert an acceleration from m/s² to units of g."""
    return value_mps2 / STANDARD_GRAVITY_MPS2
