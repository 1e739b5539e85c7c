"""Scenario files: what a train–bridge seismic run is made of, as frozen dataclasses.

A scenario TOML file has the tables ``[scenario]``, ``[bridge]``, ``[track]``, ``[train]``,
``[earthquake]``, ``[solver]`` and ``[output]``; every key has a default except the
scenario's name, so the smallest scenario file is ``[scenario] name = "x"``. Units are in the
key names. :func:`load_scenario` reports every unknown key, wrong type and impossible value in
one :class:`cosim.errors.ConfigurationError`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from cosim.config_schema import (
    field,
    finite,
    in_range,
    load_dataclass,
    non_negative,
    one_of,
    positive,
    read_toml,
)
from cosim.errors import ConfigurationError

RETRY_STEP_DIVISOR = 8
"""``solver.retry_min_step_s`` defaults to ``step_s`` over this (three halvings)."""

MONOLITHIC_DEFAULT_TOLERANCE = 1e-8
"""The monolithic contact solve's tolerance when ``solver.monolithic_tolerance`` is not given
(or ``solver.tolerance`` if that is smaller): tight enough for a reference solution."""

CASES = ("train-only", "ec8-mass", "coupled")
"""The paper's analysis cases: (i) train, no earthquake; (ii) bridge alone with 0.3·Qk
traffic mass under the earthquake; (iii) train and bridge coupled under the earthquake."""

TIMING_STARTS_S = (0.54, 3.11, 5.67)
"""Earthquake start times [s] after the first vehicle enters that put it at the midpoints of
spans 1, 3 and 5 at 120 km/h (Zeng & Dimitrakopoulos)."""

SOLVERS = ("cosim", "monolithic")
"""The solvers of a run: the co-simulation of the FMUs, or the monolithic reference."""


def _file_name(value: str) -> str | None:
    """Check: a name that can start a file name (not empty, no folder separator)."""
    if not value.strip() or "/" in value or "\\" in value or value in (".", ".."):
        return f"must be a non-empty name without '/' (it names the result files), got {value!r}"
    return None


@dataclass(frozen=True)
class ScenarioSection:
    name: str = field(check=_file_name, doc="short name, used for result file names")
    description: str = field("", doc="free text")
    case: str = field("coupled", check=one_of(*CASES), doc="analysis case")


def _radius(value: float) -> str | None:
    """Check: a positive radius, inf for a straight deck."""
    return None if value > 0 else f"must be positive (inf: straight), got {value!r}"


@dataclass(frozen=True)
class BridgeSection:
    radius_m: float = field(750.0, check=_radius, doc="radius of the horizontal curve (inf: a "
                            "straight deck)")
    spans_m: tuple[float, ...] = field((36.0, 45.0, 45.0, 45.0, 36.0), doc="span lengths")
    length_m: float = field(207.0, check=positive, doc="deck length, must equal sum(spans)")
    azimuth_deg: float = field(
        0.0, check=in_range(-360.0, 360.0), doc="deck chord azimuth, clockwise from north"
    )
    integrator: str = field("full", check=one_of("full", "modal"))
    cutoff_hz: float | None = field(None, check=positive, doc="modal integrator cut-off")
    n_modes: int | None = field(None, check=positive, doc="modal integrator mode count")
    damping_ratio: float = field(0.02, check=in_range(0.0, 0.5))
    cracked_factor: float = field(0.5, check=in_range(0.01, 1.0))


@dataclass(frozen=True)
class TrackSection:
    index: int = field(1, check=in_range(1, 2), doc="track the train runs on (1 or 2)")
    cant_rad: float = field(0.105, check=in_range(-0.2, 0.2))
    conicity: float = field(0.05, check=in_range(0.0, 0.5, open_low=True, open_high=True))
    approach_m: float = field(
        5.0, check=non_negative, doc="gap between the first wheel and the bridge at t = 0"
    )


@dataclass(frozen=True)
class TrainSection:
    vehicles: int = field(10, check=in_range(1, 100))
    vehicle: str = field("pioneer", doc="vehicle parameter set, or a .toml file as given or "
                         "relative to the scenario file")
    spacing_m: float = field(25.0, check=positive, doc="distance between vehicle fronts")
    speed_kmh: float = field(120.0, check=positive)
    contact: str = field("rigid", check=one_of("rigid", "hertz"))
    friction: float = field(0.3, check=in_range(0.0, 1.0, open_low=True))
    vehicle_fmu: str | None = field(
        None, doc="a vehicle FMU of the contact interface (docs/interface.md §2, its names and "
        "SI units) run for every vehicle instead of the project's; as given or relative to "
        "the scenario file; co-simulation only",
    )
    vehicle_mapping: str | None = field(
        None, doc="a mapping file (docs/interface.md §7) for train.vehicle_fmu whose variables "
        "carry other names or units; as given or relative to the scenario file",
    )


def _three_finite(values: tuple[float, ...]) -> str | None:
    """Check: three finite numbers."""
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        return f"must be three finite numbers (east, north, up), got {list(values)}"
    return None


@dataclass(frozen=True)
class EarthquakeSection:
    record: str = field("synthetic", doc="'synthetic' or 'files'")
    files: tuple[str, ...] = field((), doc="AT2 files (east, north, up or PEER names)")
    seed: int = field(1972, check=non_negative, doc="seed of the synthetic record")
    scale: float = field(1.0, check=non_negative)
    component_scale: tuple[float, ...] = field(
        (1.0, 1.0, 1.0), check=_three_finite,
        doc="factors on the east, north and up components, with scale: -1 turns a "
        "component's sign (a record's vertical polarity), 0 leaves it out",
    )
    start_s: float = field(0.0, check=finite,
                           doc="earthquake start relative to the first vehicle entering")


@dataclass(frozen=True)
class SolverSection:
    kind: str = field("cosim", check=one_of(*SOLVERS))
    step_s: float = field(0.002, check=in_range(1e-5, 0.05))
    scheme: str = field("gauss-seidel", check=one_of("jacobi", "gauss-seidel"))
    implicit: bool = field(True)
    acceleration: str = field(
        "iqn-ils", check=one_of("none", "constant", "aitken", "iqn-ils", "newton")
    )
    tolerance: float = field(1e-6, check=positive)
    monolithic_tolerance: float | None = field(
        None, check=positive,
        doc="Newton tolerance of the monolithic solver's contact solve: max |F - F_vehicle| "
        "over the wheel forces, relative to the largest static wheel load (default "
        "min(tolerance, 1e-8), a tight reference)",
    )
    max_iterations: int = field(20, check=positive)
    extrapolation: int = field(
        0, check=in_range(0, 2),
        doc="polynomial order (0, 1, 2) of the coupled outputs extrapolated from the last "
        "macro steps: the start of the coupling iterations (implicit) or the inputs held "
        "over the step (explicit)",
    )
    on_nonconvergence: str = field("warn", check=one_of("raise", "warn", "accept"))
    on_contact_loss: str = field(
        "warn", check=one_of("stop", "warn"),
        doc="a wheel's vertical load P <= 0 under rigid contact: stop the run or log and "
        "record the event (Hertz contact: not applied, loss of contact is physical)",
    )
    duration_s: float | None = field(
        None, check=positive,
        doc="end the run this long after the first vehicle enters the bridge (default: when "
        "the last vehicle has left it)",
    )
    cores: int = field(
        1, check=in_range(1, 64),
        doc="cores a co-simulation may use at once: its vehicle FMUs in that many processes "
        "(vehicles taken in turn by the master's and cores - 1 worker processes, whose "
        "steps run while the master steps its own); the same results whatever the number "
        "(the monolithic solver uses one)",
    )
    retry_min_step_s: float | None = field(
        None, check=non_negative,
        doc="a macro step an FMU rejects (fmi2Discard) is retried in halves down to this "
        "step size (default step_s/8: up to three halvings; 0: no retry, the run stops)",
    )

    @property
    def contact_tolerance(self) -> float:
        """Tolerance of the monolithic contact solve: ``monolithic_tolerance``, by default
        ``min(tolerance, 1e-8)``."""
        if self.monolithic_tolerance is None:
            return min(self.tolerance, MONOLITHIC_DEFAULT_TOLERANCE)
        return self.monolithic_tolerance

    @property
    def retry_min_step(self) -> float | None:
        """Smallest retried step size [s], or ``None`` when rejected steps are not retried."""
        if self.retry_min_step_s is None:
            return self.step_s / RETRY_STEP_DIVISOR
        return self.retry_min_step_s or None


@dataclass(frozen=True)
class OutputSection:
    directory: str = field("results")
    flush_s: float = field(1.0, check=positive, doc="wall-time between HDF5 flushes")


@dataclass(frozen=True)
class Scenario:
    """A complete scenario; see the module docstring for the file layout."""

    scenario: ScenarioSection = field()
    bridge: BridgeSection = field(BridgeSection())
    track: TrackSection = field(TrackSection())
    train: TrainSection = field(TrainSection())
    earthquake: EarthquakeSection = field(EarthquakeSection())
    solver: SolverSection = field(SolverSection())
    output: OutputSection = field(OutputSection())

    def problems(self) -> list[str]:
        """Cross-field checks."""
        out = []
        b = self.bridge
        if not b.spans_m or any(s <= 0 for s in b.spans_m):
            out.append("bridge.spans_m: every span must be positive")
        elif not math.isclose(sum(b.spans_m), b.length_m, rel_tol=0, abs_tol=1e-6):
            out.append(
                f"bridge.spans_m: spans sum to {sum(b.spans_m):g} m but bridge.length_m is "
                f"{b.length_m:g} m"
            )
        if b.integrator == "modal" and b.cutoff_hz is None and b.n_modes is None:
            out.append("bridge.integrator: 'modal' needs bridge.cutoff_hz or bridge.n_modes")
        eq = self.earthquake
        if eq.record not in ("synthetic", "files"):
            out.append(f"earthquake.record: must be 'synthetic' or 'files', got {eq.record!r}")
        elif eq.record == "files" and len(eq.files) != 3:
            out.append("earthquake.files: three component files are needed with record='files'")
        if self.train.vehicle_mapping is not None and self.train.vehicle_fmu is None:
            out.append("train.vehicle_mapping: maps the variables of train.vehicle_fmu, which "
                       "is not given")
        s = self.solver
        if s.retry_min_step_s is not None and s.retry_min_step_s >= s.step_s:
            out.append(f"solver.retry_min_step_s: must be smaller than solver.step_s "
                       f"({s.step_s:g} s) or 0 (no retry), got {s.retry_min_step_s:g}")
        return out

    @property
    def speed_mps(self) -> float:
        """Running speed [m/s]."""
        return self.train.speed_kmh / 3.6

    def with_overrides(self, overrides: dict[str, Any],
                       unset: Iterable[str] = ()) -> Scenario:
        """A copy with dotted keys replaced (``{"train.speed_kmh": 160}``) and the keys in
        ``unset`` back at their defaults (``"solver.duration_s"``: the whole crossing),
        re-validated."""
        data = to_dict(self)
        for dotted, value in overrides.items():
            section, _, key = dotted.partition(".")
            if section not in data or not key:
                raise ConfigurationError([f"{dotted}: unknown key"], "overrides")
            data[section][key] = value
        problems = []
        for dotted in unset:
            section, _, key = dotted.partition(".")
            table = getattr(self, section, None) if key else None
            known = ({f.name: f for f in dataclasses.fields(table)}
                     if dataclasses.is_dataclass(table) else {})
            if key not in known:
                problems.append(f"{dotted}: unknown key")
            elif (known[key].default is dataclasses.MISSING
                  and known[key].default_factory is dataclasses.MISSING):
                problems.append(f"{dotted}: has no default to go back to")
            else:
                data[section].pop(key, None)
        if problems:
            raise ConfigurationError(problems, "overrides")
        return load_dataclass(Scenario, data, context="overrides")


def to_dict(scenario: Scenario) -> dict[str, dict[str, Any]]:
    """The scenario as nested plain dictionaries (TOML-compatible apart from ``None``)."""
    from dataclasses import asdict

    out = asdict(scenario)
    for section in out.values():
        for key, value in list(section.items()):
            if isinstance(value, tuple):
                section[key] = list(value)
            elif value is None:
                del section[key]
    return out


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    path = Path(path)
    data = read_toml(path, "scenario")
    return load_dataclass(Scenario, data, context=str(path))


__all__ = ["CASES", "Scenario", "load_scenario", "replace", "to_dict"]
