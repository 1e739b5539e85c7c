"""Orientation of a record component in the global frame G (x East, y North, z Up).

PEER names a horizontal component by the azimuth its positive sense points to, in degrees
clockwise from North: ``ESO090`` is positive toward azimuth 90° (East), ``ESO180`` positive
toward azimuth 180° (South, so North = −ESO180). The vertical component is labelled ``UP``
(positive up) or ``DWN``/``DOWN`` (positive down, so Up = −DWN). The DWN convention is an
*assumption*: PEER files do not state the polarity; we read the label, like the azimuth labels,
as naming the positive sense. Pass an explicit orientation when a source says otherwise.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

_VERTICAL_UP = {"UP", "U", "V", "VER", "VERT", "Z", "HNZ", "UD"}
_VERTICAL_DOWN = {"DWN", "DOWN", "DN", "D"}


@dataclass(frozen=True)
class ComponentOrientation:
    """The positive sense of one recorded component.

    Attributes
    ----------
    direction_enu
        Unit vector (east, north, up) of the positive sense, shape (3,).
    description
        Human-readable sense, e.g. ``"azimuth 180° (toward South)"``.
    """

    direction_enu: tuple[float, float, float]
    description: str


def horizontal(azimuth_deg: float) -> ComponentOrientation:
    """Orientation of a horizontal component positive toward ``azimuth_deg`` (clockwise from N)."""
    psi = np.deg2rad(azimuth_deg)
    east, north = float(np.sin(psi)), float(np.cos(psi))
    # Remove round-off of the cardinal directions so that ESO180 maps exactly onto -North.
    east, north = (round(east, 15) + 0.0, round(north, 15) + 0.0)
    return ComponentOrientation((east, north, 0.0), f"azimuth {azimuth_deg:g}°")


def vertical(positive: str = "up") -> ComponentOrientation:
    """Orientation of a vertical component, ``positive`` = ``"up"`` or ``"down"``."""
    if positive not in ("up", "down"):
        raise ValueError(f"vertical positive sense must be 'up' or 'down', not {positive!r}")
    sign = 1.0 if positive == "up" else -1.0
    return ComponentOrientation((0.0, 0.0, sign), f"vertical, positive {positive}")


def orientation_from_label(label: str) -> ComponentOrientation | None:
    """Orientation named by a PEER component label, or ``None`` when it names none.

    Parameters
    ----------
    label
        The component field of an AT2 header (``"90"``, ``"180"``, ``"DWN"``, ``"UP"``) or a
        file stem ending in it (``"RSN96_MANAGUA_B-ESO090"``, ``"...-ESODWN"``).

    Returns
    -------
    ComponentOrientation or None
        Horizontal for an azimuth of 1–3 digits alone or of 3 digits after a station code
        (0–360°), vertical for a trailing UP/DWN/DOWN (or a label that is one of the usual
        vertical codes); None for anything else, e.g. a latitude/longitude line 2
        (``"-86.25"``) or a channel code with one or two digits (``"HN1"``, ``"BH2"``: not a
        bearing).
    """
    text = label.strip().upper()
    if text in _VERTICAL_UP:
        return vertical("up")
    if text in _VERTICAL_DOWN:
        return vertical("down")
    if "." in text or " " in text:
        return None  # a coordinate or a phrase, not a component code
    match = re.fullmatch(r"(?:.*[A-Z_\-])?(DWN|DOWN|UP)", text)
    if match:
        return vertical("up" if match.group(1) == "UP" else "down")
    # an azimuth alone (header: "90") or, after a station code, in PEER's three digits
    # ("ESO090"); a letter and one or two digits is a channel code (HN1, BH2), not a bearing
    match = re.fullmatch(r"(\d{1,3})|(?:.*[A-Z_\-])(\d{3})", text)
    if match:
        azimuth = int(match.group(1) or match.group(2))
        if 0 <= azimuth <= 360:
            return horizontal(float(azimuth))
    return None
