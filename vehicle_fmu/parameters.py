"""Parameters of a railway vehicle: one car body, two bogies, four wheelsets.

A parameter set is a TOML file in ``vehicle_fmu/data`` (or anywhere, by path) whose entries are
tables ``{ value, unit, source }`` grouped by component; see ``data/pioneer.toml``. Loading
checks every entry and reports all problems in one :class:`ValueError`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

__all__ = ["VehicleParameters"]

# dataclass field -> (TOML table, key)
_LAYOUT: dict[str, tuple[str, str]] = {
    "car_mass": ("car_body", "mass"),
    "car_inertia_x": ("car_body", "inertia_x"),
    "car_inertia_y": ("car_body", "inertia_y"),
    "car_inertia_z": ("car_body", "inertia_z"),
    "car_cg_height": ("car_body", "cg_height"),
    "floor_height": ("car_body", "floor_height"),
    "vehicle_length": ("car_body", "length"),
    "bogie_mass": ("bogie", "mass"),
    "bogie_inertia_x": ("bogie", "inertia_x"),
    "bogie_inertia_y": ("bogie", "inertia_y"),
    "bogie_inertia_z": ("bogie", "inertia_z"),
    "bogie_cg_height": ("bogie", "cg_height"),
    "bogie_semi_spacing": ("bogie", "semi_spacing"),
    "semi_wheelbase": ("bogie", "semi_wheelbase"),
    "wheelset_mass": ("wheelset", "mass"),
    "wheelset_inertia_x": ("wheelset", "inertia_x"),
    "wheelset_inertia_y": ("wheelset", "inertia_y"),
    "wheelset_inertia_z": ("wheelset", "inertia_z"),
    "wheel_radius": ("wheelset", "wheel_radius"),
    "contact_semi_spacing": ("wheelset", "contact_semi_spacing"),
    "primary_kx": ("primary", "stiffness_x"),
    "primary_ky": ("primary", "stiffness_y"),
    "primary_kz": ("primary", "stiffness_z"),
    "primary_cx": ("primary", "damping_x"),
    "primary_cy": ("primary", "damping_y"),
    "primary_cz": ("primary", "damping_z"),
    "primary_semi_spacing": ("primary", "semi_spacing"),
    "secondary_kx": ("secondary", "stiffness_x"),
    "secondary_ky": ("secondary", "stiffness_y"),
    "secondary_kz": ("secondary", "stiffness_z"),
    "secondary_cx": ("secondary", "damping_x"),
    "secondary_cy": ("secondary", "damping_y"),
    "secondary_cz": ("secondary", "damping_z"),
    "secondary_semi_spacing": ("secondary", "semi_spacing"),
    "secondary_height": ("secondary", "height"),
    "bogie_yaw_stiffness": ("secondary", "bogie_yaw_stiffness"),
    "anti_roll_stiffness": ("secondary", "anti_roll_stiffness"),
    "traction_stiffness": ("traction", "stiffness_x"),
    "traction_damping": ("traction", "damping_x"),
    "young_modulus": ("contact", "young_modulus"),
    "poisson_ratio": ("contact", "poisson_ratio"),
    "rail_crown_radius": ("contact", "rail_crown_radius"),
    "hertz_coefficient": ("contact", "hertz_coefficient"),
    "friction": ("contact", "friction"),
}

# fields that may be zero (dampers without data); all others must be > 0
_MAY_BE_ZERO = {
    "primary_cx", "primary_cy", "primary_cz", "secondary_cx", "secondary_cy", "secondary_cz",
    "bogie_yaw_stiffness", "anti_roll_stiffness",
}


@dataclass(frozen=True)
class VehicleParameters:
    """One vehicle type (SI units; heights above the rail-head plane in the static state).

    Masses [kg] and principal inertias [kg·m²] about the body axes x (forward), y (left),
    z (up) of the car body, each bogie and each wheelset. Primary suspension values are per
    axle box, secondary per bogie side; ``*_semi_spacing`` are lateral half distances [m]
    except ``bogie_semi_spacing`` (half the bogie-pivot distance) and ``semi_wheelbase``.
    ``contact_semi_spacing`` is b, half the lateral distance of the nominal contact points.
    ``traction_*`` is the longitudinal spring–damper [N/m, N·s/m] between the car body and its
    prescribed running position (what keeps the vehicle on s(t) = s0 + v·t against the
    wheelsets' net longitudinal creep force: a drag below the curve's balance speed, a push
    above it, ``docs/vehicle.md``). ``hertz_coefficient`` G gives the elastic approach
    δ = G·N^(2/3) [m] of a wheel under the normal force N [N]. ``sources`` maps each field
    to the source of its value.
    """

    name: str
    car_mass: float
    car_inertia_x: float
    car_inertia_y: float
    car_inertia_z: float
    car_cg_height: float
    floor_height: float
    vehicle_length: float
    bogie_mass: float
    bogie_inertia_x: float
    bogie_inertia_y: float
    bogie_inertia_z: float
    bogie_cg_height: float
    bogie_semi_spacing: float
    semi_wheelbase: float
    wheelset_mass: float
    wheelset_inertia_x: float
    wheelset_inertia_y: float
    wheelset_inertia_z: float
    wheel_radius: float
    contact_semi_spacing: float
    primary_kx: float
    primary_ky: float
    primary_kz: float
    primary_cx: float
    primary_cy: float
    primary_cz: float
    primary_semi_spacing: float
    secondary_kx: float
    secondary_ky: float
    secondary_kz: float
    secondary_cx: float
    secondary_cy: float
    secondary_cz: float
    secondary_semi_spacing: float
    secondary_height: float
    bogie_yaw_stiffness: float
    anti_roll_stiffness: float
    traction_stiffness: float
    traction_damping: float
    young_modulus: float
    poisson_ratio: float
    rail_crown_radius: float
    hertz_coefficient: float
    friction: float
    sources: tuple[tuple[str, str], ...] = ()

    @property
    def total_mass(self) -> float:
        """Mass of the whole vehicle [kg]."""
        return self.car_mass + 2 * self.bogie_mass + 4 * self.wheelset_mass

    @property
    def hertz_stiffness(self) -> float:
        """C_H in N = C_H·δ^1.5 [N/m^1.5], from the Hertz coefficient G: C_H = G^-1.5."""
        return float(self.hertz_coefficient ** -1.5)

    def source(self, field_name: str) -> str:
        """The source recorded for one field."""
        return dict(self.sources).get(field_name, "")

    @classmethod
    def load(cls, name_or_path: str | Path = "pioneer") -> VehicleParameters:
        """Read a parameter set by name (a file in ``vehicle_fmu/data``) or by path.

        Raises
        ------
        ValueError
            Naming every missing, non-numeric or out-of-range entry of the file.
        """
        path = Path(name_or_path)
        if path.suffix != ".toml":
            text = resources.files("vehicle_fmu").joinpath("data", f"{name_or_path}.toml")
            if not text.is_file():
                raise ValueError(f"no vehicle parameter set named {name_or_path!r}")
            data = tomllib.loads(text.read_text(encoding="utf-8"))
            where = f"vehicle parameter set {name_or_path!r}"
        else:
            if not path.is_file():
                raise ValueError(f"vehicle parameter file {path} not found")
            data = tomllib.loads(path.read_text(encoding="utf-8"))
            where = str(path)
        return cls._from_mapping(data, where)

    @classmethod
    def _from_mapping(cls, data: dict, where: str) -> VehicleParameters:
        problems: list[str] = []
        values: dict[str, float] = {}
        sources: list[tuple[str, str]] = []
        for field_name, (table, key) in _LAYOUT.items():
            entry = data.get(table, {}).get(key)
            if entry is None:
                problems.append(f"[{table}] {key}: missing")
                continue
            value = entry.get("value") if isinstance(entry, dict) else entry
            if isinstance(value, bool) or not isinstance(value, int | float):
                problems.append(f"[{table}] {key}: value must be a number, got {value!r}")
                continue
            value = float(value)
            if value < 0 or (value == 0 and field_name not in _MAY_BE_ZERO):
                problems.append(f"[{table}] {key}: must be positive, got {value}")
            values[field_name] = value
            if isinstance(entry, dict) and "source" in entry:
                sources.append((field_name, str(entry["source"])))
        if not problems:
            if not 0.0 < values["poisson_ratio"] < 0.5:
                problems.append("[contact] poisson_ratio: must lie in (0, 0.5)")
            if values["bogie_semi_spacing"] + values["semi_wheelbase"] >= values[
                "vehicle_length"
            ] / 2:
                problems.append("[car_body] length: shorter than the wheelset span")
        if problems:
            lines = "\n".join(f"  - {p}" for p in problems)
            raise ValueError(f"{where}: {len(problems)} problem(s):\n{lines}")
        names = {f.name for f in fields(cls)}
        return cls(
            name=str(data.get("name", where)),
            sources=tuple(sources),
            **{k: v for k, v in values.items() if k in names},
        )
