"""The HDF5 run-file layout, version 1: names, groups and the standard signals.

A run file holds one run. Its root attributes describe the run (see ``docs/results.md``),
``/time`` [s] holds the sample instants, shape (n,), and every signal is a dataset
``/signals/<group>/<name>`` of shape (n,) or (n, k) with the attributes ``unit`` and
``description``. Constants of a group (such as the static wheel loads) are datasets in the
same group with ``kind = "constant"``; time series carry ``kind = "series"``.
``/metrics`` holds the metrics computed at the end of the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FORMAT = "cosim-run"
"""Value of the root attribute ``format``."""

LAYOUT_VERSION = 1
"""Value of the root attribute ``layout_version`` this package writes and reads."""

STATUS_RUNNING = "running"
STATUS_COMPLETED = "completed"
STATUS_FAILED = "failed"
STATUSES = (STATUS_RUNNING, STATUS_COMPLETED, STATUS_FAILED)

SIGNALS_GROUP = "signals"
METRICS_GROUP = "metrics"
TIME_DATASET = "time"

KIND_SERIES = "series"
KIND_CONSTANT = "constant"

WHEELS_PER_VEHICLE = 8
"""Wheels k = 1..8: wheelset (k + 1) // 2 from the front, odd k left, even k right."""

CARBODY_POINTS = ("front bogie", "centre", "rear bogie")
"""Car-body floor points of the columns of ``carbody_az`` and ``carbody_ay``."""

GROUND_COMPONENTS = ("a_east", "a_north", "a_up")


def vehicle_group(number: int) -> str:
    """Group name of vehicle ``number`` (1-based): ``vehicle_01``, ``vehicle_02``, ..."""
    if number < 1:
        raise ValueError(f"vehicle numbers start at 1, not {number}")
    return f"vehicle_{number:02d}"


def is_vehicle_group(name: str) -> bool:
    """True for a group name made by :func:`vehicle_group`."""
    return name.startswith("vehicle_") and name[len("vehicle_") :].isdigit()


def wheel_label(wheel: int) -> str:
    """Human label of wheel k (1-based): ``"wheel 3 (wheelset 2, left)"``."""
    side = "left" if wheel % 2 == 1 else "right"
    return f"wheel {wheel} (wheelset {(wheel + 1) // 2}, {side})"


@dataclass(frozen=True)
class SignalSpec:
    """Declaration of one signal.

    Attributes
    ----------
    key
        ``"<group>/<name>"``, stored at ``/signals/<group>/<name>``.
    unit
        SI unit (``"m"``, ``"m/s^2"``, ``"N"``, ``"1"`` for dimensionless, ``"bool"``).
    description
        What the signal is, including its frame and sign convention.
    columns
        Number of columns k, or ``None`` for a signal of shape (n,).
    dtype
        NumPy dtype of the stored values.
    """

    key: str
    unit: str
    description: str
    columns: int | None = None
    dtype: str = "f8"

    @property
    def row_shape(self) -> tuple[int, ...]:
        """Shape of one sample: ``()`` or ``(k,)``."""
        return () if self.columns is None else (self.columns,)

    @property
    def group(self) -> str:
        return self.key.split("/", 1)[0]

    @property
    def name(self) -> str:
        return self.key.split("/", 1)[1]


def bridge_signals() -> list[SignalSpec]:
    """Deck-midpoint displacements of the bridge."""
    return [
        SignalSpec(
            "bridge/midpoint_uz",
            "m",
            "vertical displacement of the deck axis at mid-length, positive up",
        ),
        SignalSpec(
            "bridge/midpoint_ur",
            "m",
            "radial (horizontal, normal to the deck axis) displacement of the deck axis at "
            "mid-length, positive away from the curve centre",
        ),
    ]


def ground_signals() -> list[SignalSpec]:
    """Free-field ground acceleration in the global frame G."""
    names = {"a_east": "East", "a_north": "North", "a_up": "Up"}
    return [
        SignalSpec(f"ground/{key}", "m/s^2", f"free-field ground acceleration, {axis} (frame G)")
        for key, axis in names.items()
    ]


def vehicle_signals(number: int) -> list[SignalSpec]:
    """Per-vehicle signals of vehicle ``number`` (1-based)."""
    g = vehicle_group(number)
    points = ", ".join(CARBODY_POINTS)
    return [
        SignalSpec(
            f"{g}/carbody_az",
            "m/s^2",
            f"car-body floor vertical acceleration at ({points}), canted track frame T "
            "(z_T, normal to the track plane, positive up; includes the steady part in "
            "curves, v^2/R*sin(phi) - g*(1 - cos(phi)), about 0.10 m/s^2 at the paper's speed and "
            "cant)",
            columns=3,
        ),
        SignalSpec(
            f"{g}/carbody_ay",
            "m/s^2",
            f"car-body floor lateral acceleration at ({points}), canted track frame T "
            "(y_T, in the track plane, positive to the left; includes the steady "
            "uncompensated part in curves)",
            columns=3,
        ),
        SignalSpec(
            f"{g}/P",
            "N",
            "vertical (normal) wheel-rail force of wheels 1..8, positive in compression",
            columns=WHEELS_PER_VEHICLE,
        ),
        SignalSpec(
            f"{g}/Q",
            "N",
            "lateral wheel-rail force of wheels 1..8 (track frame T, positive to the left)",
            columns=WHEELS_PER_VEHICLE,
        ),
        SignalSpec(
            f"{g}/on_bridge",
            "bool",
            "the contact point of wheels 1..8 lies on the bridge",
            columns=WHEELS_PER_VEHICLE,
            dtype="bool",
        ),
        SignalSpec(
            f"{g}/contact",
            "bool",
            "wheels 1..8 are in contact with the rail",
            columns=WHEELS_PER_VEHICLE,
            dtype="bool",
        ),
        SignalSpec(
            f"{g}/wheelset_dy",
            "m",
            "lateral position of wheelsets 1..4 (from the front) relative to the rails under "
            "them: the wheelset's y_T less the mean lateral rail displacement of its wheels "
            "(positive to the left; NaN when the vehicle does not provide it). The model has "
            "no flange: a real wheel touches the rail with its flange after 3-9 mm",
            columns=WHEELS_PER_VEHICLE // 2,
        ),
    ]


def coupling_signals() -> list[SignalSpec]:
    """Co-simulation coupling diagnostics per macro step."""
    return [
        SignalSpec("coupling/iterations", "1",
                   "coupling iterations of the macro step ending at this sample "
                   "(0 at the initial sample, which ends no step)", dtype="i4"),
        SignalSpec("coupling/residual", "1",
                   "final coupling residual of the macro step ending at this sample "
                   "(0 at the initial sample)"),
    ]


def standard_signals(n_vehicles: int, coupling: bool = True) -> list[SignalSpec]:
    """The standard signal set of a seismic train–bridge run."""
    specs = bridge_signals() + ground_signals()
    for number in range(1, n_vehicles + 1):
        specs += vehicle_signals(number)
    if coupling:
        specs += coupling_signals()
    return specs


def as_array(values: object, spec: SignalSpec) -> np.ndarray:
    """``values`` as an array of the signal's dtype (no shape check)."""
    return np.asarray(values, dtype=np.dtype(spec.dtype))
