"""From a scenario and an analysis case to a run plan: geometry, start positions, time grid.

The clock of a run starts at t = 0 with the train at rest on the embankment, its first
wheel ``track.approach_m`` before the bridge start, every vehicle in quasi-static
equilibrium. The **analysis window** runs from the first wheel entering the bridge,
t_in = approach / v, to the last wheel of the last vehicle leaving it, t_out; the run ends at
the last grid instant t_n = n·h < t_out, less than one step before the last wheel leaves (or
earlier with ``solver.duration_s``). Run files
record the analysis time τ = t − t_in, zero when the first vehicle enters, which is also the
clock of the earthquake start ``earthquake.start_s``.

The vehicles run on a circular line of the bridge's radius and cant at the bridge's offset of
the scenario's track: the same geometry as the bridge model's track line
``model.mesh.tracks[j − 1]``, extended by straight-on circular approach and exit lengths.
Arc lengths s are measured along that track from the bridge start (negative before it).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from bridge_fmu.parameters import BridgeParameters
from cosim.errors import ConfigurationError
from cosim.scenario.config import CASES, Scenario
from cosim.study.bridge_data import bridge_parameters
from vehicle_fmu.layout import vehicle_layout
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment, TrackLine

log = logging.getLogger(__name__)

#: (duration, exit time) pairs already warned of as longer than the crossing
_LONGER_THAN_THE_CROSSING: set[tuple[float, float]] = set()

LINE_MARGIN_M = 20.0
"""Extra line length [m] before the last vehicle's rear end and after the train's front."""


@dataclass(frozen=True)
class RunPlan:
    """Everything a solver needs to run one analysis case of a scenario.

    Attributes
    ----------
    scenario
        The scenario (with the case below).
    case
        ``train-only``, ``ec8-mass`` or ``coupled``.
    bridge
        Bridge parameters (paper bridge with the scenario's geometry).
    vehicle
        Parameters of the vehicle type.
    n_vehicles
        Vehicles modelled: the scenario's train, none in ``ec8-mass``.
    speed_mps
        Running speed [m/s].
    track_index, track_offset_m
        Track j (1-based) and its offset e_j from the deck axis [m], + left.
    front_overhang_m
        Car-body front end to the first wheelset [m].
    s_front0_m
        Arc length of the first vehicle's front end at t = 0 along track j from the bridge
        start [m] (negative: on the approach).
    approach_sigma_m, line_sigma_m
        Reference-axis length of the modelled line before the bridge, and in all [m].
    bridge_track_length_m
        Arc length of track j on the bridge [m].
    step_s, n_steps
        Macro step h [s] and number of steps of the run.
    entry_time_s, exit_time_s
        First wheel reaching the bridge, last wheel leaving it [s], on the run's clock.
    earthquake
        Whether the case has an earthquake.
    earthquake_start_s
        Earthquake start relative to ``entry_time_s`` [s].
    """

    scenario: Scenario
    case: str
    bridge: BridgeParameters
    vehicle: VehicleParameters
    n_vehicles: int
    speed_mps: float
    track_index: int
    track_offset_m: float
    front_overhang_m: float
    s_front0_m: float
    approach_sigma_m: float
    line_sigma_m: float
    bridge_track_length_m: float
    step_s: float
    n_steps: int
    entry_time_s: float
    exit_time_s: float
    earthquake: bool
    earthquake_start_s: float

    @property
    def stop_time_s(self) -> float:
        """End of the run, n·h [s]."""
        return self.n_steps * self.step_s

    @property
    def cut_by_duration(self) -> bool:
        """True when ``solver.duration_s`` ends the run before the last wheel leaves."""
        return _cut_by(self.scenario.solver.duration_s, self.entry_time_s, self.exit_time_s)

    @property
    def window_end_s(self) -> float:
        """End of the analysis window actually run, on the analysis clock τ = t − t_in [s]:
        the last wheel leaving the bridge, t_out − t_in (the run's last instant lies less
        than one step before it), or, when ``solver.duration_s`` cuts the run, the run's
        last instant n·h − t_in."""
        if self.cut_by_duration:
            return self.stop_time_s - self.entry_time_s
        return self.exit_time_s - self.entry_time_s

    @property
    def earthquake_time_s(self) -> float:
        """Earthquake start on the run's clock [s]."""
        return self.entry_time_s + self.earthquake_start_s

    @property
    def train_length_m(self) -> float:
        """First vehicle's front end to the last vehicle's rear end [m]."""
        n = self.scenario.train.vehicles
        return (n - 1) * self.scenario.train.spacing_m + self.vehicle.vehicle_length

    def vehicle_line(self) -> TrackLine:
        """The vehicles' track line; arc length s_line = s + :attr:`line_bridge_start_m`.

        Its heading at the bridge start equals the deck's (dψ/dσ = −κ), so the vehicles map
        the ground acceleration onto their frames as the bridge does."""
        alignment = Alignment.circular_through(
            self.bridge.radius, self.line_sigma_m, self.bridge.azimuth0,
            self.approach_sigma_m, cant=self.bridge.cant)
        return alignment.track(self.track_offset_m)

    @property
    def line_bridge_start_m(self) -> float:
        """Arc length of the bridge start along :meth:`vehicle_line` [m]."""
        return float(self.vehicle_line().s(self.approach_sigma_m))


def _wheelset_span(vehicle: VehicleParameters) -> tuple[float, float]:
    """(front end → first wheelset, front end → last wheelset) [m]."""
    layout = vehicle_layout(vehicle)
    offsets = layout.offset[layout.wheelsets]
    return float(offsets.min()), float(offsets.max())


def _cut_by(duration_s: float | None, entry_s: float, exit_s: float) -> bool:
    """Whether a run of ``duration_s`` [s] from the entry ends before the exit time [s]."""
    return duration_s is not None and entry_s + duration_s < exit_s


def plan_run(scenario: Scenario, case: str | None = None,
             wheelset_span: tuple[float, float] | None = None) -> RunPlan:
    """The run plan of ``scenario`` for ``case`` (default: the scenario's own case).

    ``wheelset_span`` (front end → first wheel, front end → last wheel [m]) replaces the
    geometry of ``train.vehicle`` in placing the train and timing the run (a vehicle FMU of
    ``train.vehicle_fmu``, :func:`cosim.study.fmus.wheelset_span`).

    Raises
    ------
    ConfigurationError
        Unknown case, unknown vehicle type, vehicles closer than their length, or a bridge
        the model cannot represent.
    """
    case = scenario.scenario.case if case is None else case
    if case not in CASES:
        raise ConfigurationError([f"case {case!r} is not one of {', '.join(CASES)}"],
                                 scenario.scenario.name)
    bridge = bridge_parameters(scenario)
    try:
        vehicle = VehicleParameters.load(scenario.train.vehicle)
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigurationError([f"train.vehicle: {exc}"], scenario.scenario.name) from None
    train = scenario.train
    if train.vehicles > 1 and train.spacing_m < vehicle.vehicle_length:
        raise ConfigurationError(
            [f"train.spacing_m: {train.spacing_m:g} m between vehicle fronts is less than a "
             f"vehicle's length, {vehicle.vehicle_length:g} m: the vehicles would overlap"],
            scenario.scenario.name)
    j = scenario.track.index
    offset = bridge.track_offsets[j - 1]
    kappa = 1.0 / bridge.radius if math.isfinite(bridge.radius) else 0.0
    scale = 1.0 - kappa * offset  # ds/dσ on track j
    v = scenario.speed_mps
    first, last = _wheelset_span(vehicle) if wheelset_span is None else wheelset_span
    rear_wheel = (train.vehicles - 1) * train.spacing_m + last  # front end → last wheelset
    approach = scenario.track.approach_m
    s_front0 = -approach + first  # the front end is the overhang ahead of the first wheel
    on_bridge = bridge.length * scale
    entry = approach / v
    exit_ = (approach + on_bridge + rear_wheel - first) / v
    h = scenario.solver.step_s
    duration = scenario.solver.duration_s
    # the last grid instant with the last wheel still on the bridge: one step later no
    # wheel is on it and the rail inputs of every vehicle drop to zero, which a relative
    # convergence measure cannot judge
    whole = math.ceil(exit_ / h - 1e-9) - 1
    if _cut_by(duration, entry, exit_):
        # never past the whole passage's last step (a cut just short of the exit time)
        n_steps = min(math.ceil((entry + duration) / h - 1e-9), whole)
    else:
        n_steps = whole
        if duration is not None and (duration, exit_) not in _LONGER_THAN_THE_CROSSING:
            _LONGER_THAN_THE_CROSSING.add((duration, exit_))  # once, not once per study run
            log.warning("solver.duration_s = %g s reaches past the crossing: the run ends "
                        "when the last wheel leaves the bridge, at τ = %.3f s", duration,
                        whole * h - entry)
    n_steps = max(1, n_steps)
    train_length = (train.vehicles - 1) * train.spacing_m + vehicle.vehicle_length
    approach_sigma = (approach - first + train_length) / scale + LINE_MARGIN_M
    travel = v * n_steps * h
    after_sigma = max(0.0, (travel - approach + first - on_bridge) / scale) + LINE_MARGIN_M
    return RunPlan(
        scenario=scenario, case=case, bridge=bridge, vehicle=vehicle,
        n_vehicles=0 if case == "ec8-mass" else train.vehicles, speed_mps=v,
        track_index=j, track_offset_m=offset, front_overhang_m=first, s_front0_m=s_front0,
        approach_sigma_m=approach_sigma,
        line_sigma_m=approach_sigma + bridge.length + after_sigma,
        bridge_track_length_m=on_bridge, step_s=h, n_steps=n_steps, entry_time_s=entry,
        exit_time_s=exit_, earthquake=case != "train-only",
        earthquake_start_s=scenario.earthquake.start_s,
    )
