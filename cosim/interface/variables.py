"""The canonical variables of the wheel–rail contact interface (``docs/interface.md``).

Every vehicle FMU exposes the same variables for its eight wheels and the ground motion,
and may expose the monitoring outputs a study records and the parameters it sets; every
bridge FMU exposes ``n_contacts`` contact slots, the ground motion and the deck-midpoint
monitoring outputs. Names are FMI 2.0 structured names (``wheel[3].Fz``), units SI.

Frames and signs: forces and rail motions are components in the canted track frame T of the
contact point's track (x along the track, y to the left in the track plane, z normal to it,
up); ground accelerations are components in the global frame G (East, North, Up).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Literal

__all__ = [
    "FLOOR_POINTS",
    "GROUND_INPUTS",
    "UNIT_BASE",
    "WHEELS_PER_VEHICLE",
    "InterfaceVariable",
    "bridge_variables",
    "contact_name",
    "is_interface_name",
    "vehicle_monitors",
    "vehicle_parameters",
    "vehicle_variables",
    "wheel_name",
]

Causality = Literal["input", "output", "parameter", "structuralParameter"]
VariableType = Literal["Real", "Integer", "Boolean", "String"]

WHEELS_PER_VEHICLE = 8
"""Wheels of a vehicle: k = 1..8, wheelset (k + 1) // 2 from the front, odd k left."""

FLOOR_POINTS = 3
"""Car-body floor points of the optional comfort outputs ``floor[1..3]``: above the front
bogie, the centre, above the rear bogie."""

UNIT_BASE: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "mm": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "kN": {"kg": 1, "m": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "rad": {"rad": 1},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "1": {},
}
"""SI base-unit exponents of the unit names used by the FMUs (for ``UnitDefinitions``)."""

UNIT_FACTOR: dict[str, float] = {"kN": 1000.0, "mm": 1.0e-3}
"""Factor to the SI unit of units that are not coherent SI (``BaseUnit factor``)."""


@dataclass(frozen=True)
class InterfaceVariable:
    """One FMI variable of the contact interface.

    Attributes
    ----------
    name
        FMI structured name, e.g. ``"wheel[3].Fz"``.
    causality
        FMI causality seen from the FMU: ``"input"``, ``"output"`` or ``"parameter"``.
    type
        FMI type: ``"Real"``, ``"Integer"`` or ``"Boolean"``.
    unit
        Unit name (``"m"``, ``"m/s"``, ``"m/s2"``, ``"N"``), ``None`` for non-Real variables.
    description
        Meaning, frame and sign convention, as in ``docs/interface.md``.
    start
        The start value the interface requires (in ``unit``), ``None`` when it requires none
        (vehicle inputs: 0).
    independent
        An output that must declare ``dependencies=""`` in ModelStructure/Outputs (the
        vehicle's running positions, which the master treats as final after the first
        attempt at a step).
    optional
        An FMU may leave it out (the rail's velocity along the track and its yaw, added in
        version 1.1 of the interface, the parameters a study sets,
        :func:`vehicle_parameters`, and the monitoring outputs it records,
        :func:`vehicle_monitors`); when declared, it must be declared as the interface says.
    study_use
        A variable a study uses when the FMU declares it with this causality (the
        parameters it sets, the monitoring outputs it records): one declared without a unit
        is taken to be in the interface unit, and one declared with another causality is
        not this variable (the FMU's own, left alone) unless a mapping names it.
    """

    name: str
    causality: Causality
    type: VariableType
    unit: str | None
    description: str
    start: float | None = None
    independent: bool = False
    optional: bool = False
    study_use: bool = False

    @property
    def variabilities(self) -> tuple[str, ...]:
        """The variabilities the interface accepts: ``fixed`` or ``tunable`` for a parameter,
        else ``continuous`` for a Real and ``discrete`` for others."""
        if self.causality == "parameter":
            return ("fixed", "tunable")
        return ("continuous",) if self.type == "Real" else ("discrete",)


def wheel_name(k: int, quantity: str) -> str:
    """Return the interface name of quantity ``quantity`` of wheel ``k`` (1-based)."""
    return f"wheel[{k}].{quantity}"


def contact_name(i: int, quantity: str) -> str:
    """Return the interface name of quantity ``quantity`` of bridge contact slot ``i``."""
    return f"contact[{i}].{quantity}"


_WHEEL_OUTPUTS: tuple[tuple[str, VariableType, str | None, str], ...] = (
    ("s", "Real", "m", "arc length of the contact point along its track"),
    ("v", "Real", "m/s", "ds/dt of the contact point"),
    ("track", "Integer", None, "index j (1-based) of the track the wheel runs on"),
    ("y", "Real", "m", "lateral position of the contact point in T from the track centre line"),
    ("Fx", "Real", "N", "force of the wheel on the rail, x_T component (along the track)"),
    ("Fy", "Real", "N", "force of the wheel on the rail, y_T component (to the left)"),
    ("Fz", "Real", "N", "force of the wheel on the rail, z_T component (up; weight < 0)"),
    ("on_bridge", "Boolean", None, "the contact point lies on the bridge"),
)

_PRESCRIBED = frozenset({"s", "v", "track", "on_bridge"})
"""Vehicle outputs prescribed by the running motion: ``dependencies=""`` (§5)."""

_RAIL_QUANTITIES: tuple[tuple[str, str, str], ...] = (
    ("uy", "m", "rail-head displacement at the contact point, y_T component"),
    ("uz", "m", "rail-head displacement at the contact point, z_T component"),
    ("vy", "m/s", "total time derivative of uy following the contact point"),
    ("vz", "m/s", "total time derivative of uz following the contact point"),
    ("ay", "m/s2", "second total time derivative of uy following the contact point"),
    ("az", "m/s2", "second total time derivative of uz following the contact point"),
)

_RAIL_OPTIONAL: tuple[tuple[str, str, str], ...] = (
    ("vx", "m/s", "velocity of the rail-head material at the contact point, x_T component "
     "(along the track; no convective term)"),
    ("yaw", "rad", "yaw of the rail head at the contact point, du_y/ds (rotation about z_T, "
     "positive turning left)"),
)
"""Rail quantities an FMU may leave out (interface 1.1). A vehicle without them takes the
rail at rest along the track and unyawed; connections must then leave them out."""

GROUND_INPUTS: tuple[InterfaceVariable, ...] = (
    InterfaceVariable("ground.a_east", "input", "Real", "m/s2", "free-field ground acc., East"),
    InterfaceVariable("ground.a_north", "input", "Real", "m/s2", "free-field ground acc., North"),
    InterfaceVariable("ground.a_up", "input", "Real", "m/s2", "free-field ground acc., Up"),
)
"""The three free-field ground-acceleration inputs, components in G."""

DECK_MONITORS: tuple[InterfaceVariable, ...] = (
    InterfaceVariable("deck_mid.uz", "output", "Real", "m", "deck midpoint vertical disp., up"),
    InterfaceVariable(
        "deck_mid.ur", "output", "Real", "m", "deck midpoint radial disp., away from centre"
    ),
    InterfaceVariable("deck_mid.az", "output", "Real", "m/s2", "deck midpoint vertical acc."),
    InterfaceVariable("deck_mid.ar", "output", "Real", "m/s2", "deck midpoint radial acc."),
)
"""Monitoring outputs of the bridge FMU at the deck midpoint (relative to the ground)."""


_STUDY_PARAMETERS: tuple[tuple[str, VariableType, str | None, str], ...] = (
    ("speed", "Real", "m/s", "running speed"),
    ("s_front0", "Real", "m", "arc length of this vehicle's front end at t = 0 along its track, "
     "from the bridge start (negative on the approach)"),
    ("track", "Integer", None, "index j (1-based) of the track the vehicle runs on"),
    ("bridge_length", "Real", "m", "arc length of the track on the bridge (the wheel is on the "
     "bridge for 0 <= s <= bridge_length)"),
)


def vehicle_parameters() -> tuple[InterfaceVariable, ...]:
    """Return the parameters a study sets on a vehicle FMU when the FMU declares them
    (``docs/interface.md`` §2.1): ``speed`` [m/s], ``s_front0`` [m], ``track`` and
    ``bridge_length`` [m].

    They are optional; one declared as a parameter (causality ``parameter``, variability
    ``fixed`` or ``tunable``) has this type and unit (a Real without a unit is taken to be
    in it) or is mapped (§7), so that the study does not set, say, metres into a
    millimetre parameter.
    """
    return tuple(InterfaceVariable(name, "parameter", typ, unit, text, optional=True,
                                   study_use=True)
                 for name, typ, unit, text in _STUDY_PARAMETERS)


def vehicle_monitors(n_wheels: int = WHEELS_PER_VEHICLE) -> tuple[InterfaceVariable, ...]:
    """Return the optional monitoring outputs of a vehicle FMU that a study records
    (``docs/interface.md`` §2.1): the car-body floor accelerations ``floor.ay``, ``floor.az``
    at the centre and ``floor[1..3].ay``, ``.az`` (above the front bogie, the centre, above
    the rear bogie) [m/s², components in T], and each wheelset's lateral position relative to
    the rails under it ``wheelset[1..n_wheels/2].dy`` [m, y_T].

    They are optional; an FMU that declares one as an output declares it in this unit (or
    without a unit, taken to be this one), or maps it (§7), so that the run file does not
    record, say, millimetres as metres.
    """
    floor = [("floor", "centre")] + [(f"floor[{p}]", where) for p, where in zip(
        range(1, FLOOR_POINTS + 1), ("above the front bogie", "centre", "above the rear bogie"),
        strict=True)]
    out = [InterfaceVariable(f"{point}.a{c}", "output", "Real", "m/s2",
                             f"car-body floor acceleration {where}, {c}_T component",
                             optional=True, study_use=True)
           for point, where in floor for c in "yz"]
    out += [InterfaceVariable(f"wheelset[{w}].dy", "output", "Real", "m",
                              "lateral position of the wheelset relative to the rails under it "
                              "(its lateral coordinate less the mean uy of its two wheels), y_T",
                              optional=True, study_use=True)
            for w in range(1, n_wheels // 2 + 1)]
    return tuple(out)


def vehicle_variables(n_wheels: int = WHEELS_PER_VEHICLE) -> tuple[InterfaceVariable, ...]:
    """Return the interface variables of a vehicle FMU.

    Parameters
    ----------
    n_wheels
        Number of wheels (8 for a four-axle vehicle).

    Returns
    -------
    tuple of InterfaceVariable
        Per wheel the eight outputs, the six rail inputs and the optional ``vx`` and
        ``yaw``, followed by the ground inputs, the optional monitoring outputs
        (:func:`vehicle_monitors`) and the optional parameters a study sets
        (:func:`vehicle_parameters`).
    """
    out: list[InterfaceVariable] = []
    for k in range(1, n_wheels + 1):
        for q, typ, unit, text in _WHEEL_OUTPUTS:
            out.append(InterfaceVariable(wheel_name(k, q), "output", typ, unit, text,
                                         independent=q in _PRESCRIBED))
        for q, unit, text in _RAIL_QUANTITIES:
            out.append(InterfaceVariable(wheel_name(k, q), "input", "Real", unit, text,
                                         start=0.0))
        for q, unit, text in _RAIL_OPTIONAL:
            out.append(InterfaceVariable(wheel_name(k, q), "input", "Real", unit, text,
                                         start=0.0, optional=True))
    return (*out, *(replace(v, start=0.0) for v in GROUND_INPUTS),
            *vehicle_monitors(n_wheels), *vehicle_parameters())


def bridge_variables(n_contacts: int) -> tuple[InterfaceVariable, ...]:
    """Return the interface variables a bridge FMU with ``n_contacts`` slots must expose.

    Parameters
    ----------
    n_contacts
        Number of contact slots (the structural parameter ``n_contacts``), at least 1.

    Returns
    -------
    tuple of InterfaceVariable
        Per slot the eight inputs, the six rail outputs and the optional ``vx`` and ``yaw``,
        then the ground inputs and the deck-midpoint monitors.

    Raises
    ------
    ValueError
        If ``n_contacts`` < 1.
    """
    if n_contacts < 1:
        raise ValueError(f"n_contacts must be at least 1, got {n_contacts}")
    out: list[InterfaceVariable] = []
    slot_inputs: tuple[tuple[str, VariableType, str | None, str], ...] = (
        ("active", "Boolean", None, "the slot carries a wheel on the bridge"),
        *(w for w in _WHEEL_OUTPUTS if w[0] != "on_bridge"),
    )
    for i in range(1, n_contacts + 1):
        for q, typ, unit, text in slot_inputs:
            out.append(InterfaceVariable(contact_name(i, q), "input", typ, unit, text))
        for q, unit, text in _RAIL_QUANTITIES:
            out.append(InterfaceVariable(contact_name(i, q), "output", "Real", unit, text))
        for q, unit, text in _RAIL_OPTIONAL:
            out.append(InterfaceVariable(contact_name(i, q), "output", "Real", unit, text,
                                         optional=True))
    return (*out, *GROUND_INPUTS, *DECK_MONITORS)


def _name_patterns() -> frozenset[str]:
    """Every interface name with its wheel, slot, wheelset or floor-point index replaced by
    ``[#]``."""
    # two wheels: the smallest vehicle with a wheelset, for the name of wheelset[1].dy
    names = {v.name for v in (*vehicle_variables(2), *bridge_variables(1))}
    return frozenset(n.replace("[1]", "[#]") for n in names)


_INDEX = re.compile(r"\[([1-9][0-9]*)\]")
_PATTERNS = _name_patterns()


def is_interface_name(name: str) -> bool:
    """Whether ``name`` is a variable of the vehicle or the bridge interface (any wheel,
    slot, wheelset or floor-point index ≥ 1), e.g. ``wheel[3].Fz``, ``contact[12].active``,
    ``ground.a_up``, ``wheelset[2].dy``."""
    return _INDEX.sub("[#]", name, count=1) in _PATTERNS
