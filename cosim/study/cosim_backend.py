"""The co-simulation of a run plan: the bridge FMU, one vehicle FMU per vehicle and an
in-process ground-motion source, coupled by the master (``cosim.master``).

Connections follow ``docs/interface.md`` §4: wheel k of vehicle m (both 1-based) feeds bridge
slot i = 8·(m − 1) + k (``on_bridge → active``, ``track``, ``s``, ``v``, ``y``, ``Fx``,
``Fy``, ``Fz``), the slot's rail motion goes back to the wheel, and the ground source feeds
every FMU's ``ground.*`` inputs. Scheme, acceleration, tolerance, iteration limit and
non-convergence policy come from the scenario's ``[solver]`` table; the Gauss–Seidel order is
ground, vehicles, bridge. A macro step an FMU rejects (fmi2Discard) is retried in halves
down to ``solver.retry_min_step_s`` and every retry is recorded
(:mod:`cosim.study.retries`).

Convergence is checked per coupled quantity with ``relative`` measures (preCICE sense) at the
scenario's tolerance: wheel forces into the bridge, and the rail displacements, velocities
and accelerations into the vehicles, each scaled by a typical magnitude so that the
accelerations see comparable residuals. The prescribed running positions and the ground
motion do not change within a step.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from cosim.ground_motion import GroundMotion
from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution, RunSummary
from cosim.master.inprocess import InProcessSubsystem
from cosim.master.observers import Observer, ProgressBar
from cosim.master.remote import FmuHost
from cosim.master.retry import DiscardRetry
from cosim.master.schemes import Scheme, make_scheme
from cosim.master.system import ConnectionSpec
from cosim.master.variables import VariableType
from cosim.study.bridge_data import bridge_data, write_bridge_file
from cosim.study.contact_loss import ContactLossMonitor, ContactLossObserver
from cosim.study.cores import allowed_cores
from cosim.study.fmus import VehicleFmu, project_fmus
from cosim.study.ground import GROUND_OUTPUTS, GroundSource
from cosim.study.retries import DiscardNotingFmu, RejectionNotes, RetryRecorder, retry_table
from cosim.study.setup import RunPlan
from cosim.study.signals import RunSink, VehicleSample
from vehicle_fmu.model import WARM_STEP_TOLERANCE

log = logging.getLogger(__name__)

WHEELS = 8
WHEELSETS = WHEELS // 2
WHEEL_TO_SLOT = ("track", "s", "v", "y", "Fx", "Fy", "Fz")
RAIL_TO_WHEEL = ("uy", "uz", "vy", "vz", "ay", "az", "vx", "yaw")

FORCE_SCALE_N = 1.0e5
"""Typical wheel force [N] (a static wheel load is 60–90 kN)."""
RAIL_SCALES = {"u": 1.0e-3, "v": 1.0e-2, "a": 1.0}
"""Typical rail displacement [m], velocity [m/s] and acceleration [m/s²] under a train
(``v`` covers the velocity along the track ``vx`` too)."""
RAIL_YAW_SCALE = 1.0e-4
"""Typical yaw of the rail [rad] (a lateral deflection of millimetres over a span)."""
FIRST_WHEEL_TOLERANCE_M = 1.0e-3
"""Largest difference [m] between a vehicle FMU's first wheel at the start and the run
plan's before the recorder warns that the analysis clock is off."""
RELATIVE_FLOOR = 1.0
"""Floor of the relative measures' reference norm, in typical magnitudes: a quantity whose
norm over all wheels lies below its scale (rail accelerations of 0.1 m/s² in the train-only
case, against 2.5–44 m/s² under the earthquake) is converged to tolerance × scale instead
of relative to itself (``docs/study.md``)."""


def vehicle_name(number: int) -> str:
    """Instance name of vehicle ``number`` (1-based, from the front)."""
    return f"vehicle_{number:02d}"


def slot(number: int, wheel: int) -> int:
    """Bridge contact slot (1-based) of wheel ``wheel`` of vehicle ``number``."""
    return WHEELS * (number - 1) + wheel


def connections(n_vehicles: int, rail: Sequence[str] = RAIL_TO_WHEEL) -> list[ConnectionSpec]:
    """Connections of a train of ``n_vehicles`` with the bridge and the ground source; the
    rail quantities ``rail`` go back to the wheels (all of :data:`RAIL_TO_WHEEL` by default;
    a vehicle FMU without the interface's optional ones gets only those it declares)."""
    out = []
    for m in range(1, n_vehicles + 1):
        veh = vehicle_name(m)
        for k in range(1, WHEELS + 1):
            i = slot(m, k)
            out.append(ConnectionSpec(veh, f"wheel[{k}].on_bridge", "bridge",
                                      f"contact[{i}].active"))
            out += [ConnectionSpec(veh, f"wheel[{k}].{q}", "bridge", f"contact[{i}].{q}")
                    for q in WHEEL_TO_SLOT]
            out += [ConnectionSpec("bridge", f"contact[{i}].{q}", veh, f"wheel[{k}].{q}")
                    for q in rail]
    for target in ["bridge"] + [vehicle_name(m) for m in range(1, n_vehicles + 1)]:
        out += [ConnectionSpec("ground", q, target, f"ground.{q}") for q in GROUND_OUTPUTS]
    return out


def vehicle_start_values(plan: RunPlan, number: int) -> dict[str, float | int | bool]:
    """Parameters of vehicle FMU ``number`` (Real, Integer and Boolean ones): warm
    repeated steps when the coupling tolerance is at least
    :data:`~vehicle_fmu.model.WARM_STEP_TOLERANCE`, except under interface Newton, whose
    finite differences of repeated steps would see the warm steps' scatter."""
    sc = plan.scenario
    return {
        "warm_steps": (sc.solver.tolerance >= WARM_STEP_TOLERANCE
                       and sc.solver.acceleration != "newton"),
        "speed": plan.speed_mps, "s_front0": plan.s_front0_m, "position_in_train": number,
        "vehicle_spacing": sc.train.spacing_m, "conicity": sc.track.conicity,
        "friction": sc.train.friction, "track": plan.track_index,
        "radius": plan.bridge.radius, "cant": plan.bridge.cant,
        "track_offset": plan.track_offset_m, "approach_length": plan.approach_sigma_m,
        "bridge_length": plan.bridge.length, "line_length": plan.line_sigma_m,
        "azimuth_bridge_start": plan.bridge.azimuth0,
    }


def third_party_start_values(plan: RunPlan, number: int,
                             declared: set[str]) -> dict[str, float | int]:
    """Parameters of a vehicle FMU of ``train.vehicle_fmu`` (vehicle ``number``, 1-based):
    those of :data:`cosim.study.fmus.STUDY_PARAMETERS` it declares (``declared``: their
    interface names), by interface name in SI units (a mapped FMU's subsystem converts
    them); ``s_front0`` is this vehicle's own front end."""
    values: dict[str, float | int] = {
        "speed": plan.speed_mps,
        "s_front0": plan.s_front0_m - (number - 1) * plan.scenario.train.spacing_m,
        "track": plan.track_index, "bridge_length": plan.bridge_track_length_m,
    }
    return {k: v for k, v in values.items() if k in declared}


def bridge_start_values(plan: RunPlan) -> dict[str, float | int | bool]:
    """Parameters of the bridge FMU (Real, Integer and Boolean ones)."""
    b = plan.scenario.bridge
    return {"n_modes": int(b.n_modes or 0), "modal_cutoff": float(b.cutoff_hz or 0.0),
            "damping_ratio": b.damping_ratio, "ec8_traffic_mass": plan.case == "ec8-mass"}


def measures(tolerance: float, rail: Sequence[str] = RAIL_TO_WHEEL) -> list[ConvergenceMeasure]:
    """Relative convergence measures per coupled quantity (see the module docstring), for
    the rail quantities ``rail`` connected to the vehicles."""
    out = [ConvergenceMeasure("relative", tolerance, "bridge.contact[[]*].F?", FORCE_SCALE_N,
                              RELATIVE_FLOOR)]
    for prefix, scale in RAIL_SCALES.items():
        out.append(ConvergenceMeasure("relative", tolerance, f"vehicle_*.wheel[[]*].{prefix}?",
                                      scale, RELATIVE_FLOOR))
    if "yaw" in rail:
        out.append(ConvergenceMeasure("relative", tolerance, "vehicle_*.wheel[[]*].yaw",
                                      RAIL_YAW_SCALE, RELATIVE_FLOOR))
    return out


def scheme(plan: RunPlan, rail: Sequence[str] = RAIL_TO_WHEEL) -> Scheme:
    """The coupling scheme of the scenario's ``[solver]`` table, for the rail quantities
    ``rail`` connected to the vehicles."""
    s = plan.scenario.solver
    order = ["ground"] + [vehicle_name(m) for m in range(1, plan.n_vehicles + 1)] + ["bridge"]
    if not s.implicit:
        return make_scheme(s.scheme, False, order=order, extrapolation=s.extrapolation)
    return make_scheme(
        s.scheme, True, acceleration=make_acceleration(s.acceleration),
        measures=measures(s.tolerance, rail) if plan.n_vehicles else [],  # (ii): no vehicle
        default_measure=ConvergenceMeasure("absolute", s.tolerance),
        max_iterations=s.max_iterations, policy=s.on_nonconvergence, order=order,
        extrapolation=s.extrapolation)


class CosimRecorder(Observer):
    """Observer that hands every recorded instant of the co-simulation to a :class:`RunSink`.

    Car-body floor accelerations are read from the vehicle FMUs' ``floor.ay``/``floor.az``
    (centre of the floor); the front- and rear-bogie columns are NaN unless the FMU also
    provides ``floor[1..3].ay``/``.az``, and all three are NaN for a vehicle FMU without
    them (a third-party FMU need not have them, ``docs/interface.md`` §2.1). The wheelsets'
    lateral positions relative to the rails come from ``wheelset[1..4].dy`` (NaN without).

    Recording is kept off the hot path: each instant costs one gather of the recorded
    outputs into a preallocated block, and the block goes to the sink as one
    ``append_block`` when the run file is about to write (its flush interval has passed),
    when the block is full, and when the run ends, normally or not. What a killed process
    loses is therefore still bounded by the run file's flush interval.
    """

    BLOCK_ROWS = 256
    """Instants gathered before they are handed over at the latest."""

    def __init__(self, sink: RunSink, n_vehicles: int, time_offset_s: float,
                 first_wheel_s: float | None = None, vehicle_set: str = "") -> None:
        self.sink = sink
        self.n_vehicles = n_vehicles
        self.time_offset_s = time_offset_s
        self.first_wheel_s = first_wheel_s  # the run plan's [m]; None: not checked
        self.vehicle_set = vehicle_set

    def started(self, system, start_time, step_size, n_steps) -> None:
        real = {n: k for k, n in enumerate(system.output_names[VariableType.REAL])}
        boolean = {n: k for k, n in enumerate(system.output_names[VariableType.BOOLEAN])}
        self._real = system.outputs[VariableType.REAL]
        self._bool = system.outputs[VariableType.BOOLEAN]
        if self.first_wheel_s is not None and self.n_vehicles:
            first = float(self._real[real[f"{vehicle_name(1)}.wheel[1].s"]])
            if abs(first - self.first_wheel_s) > FIRST_WHEEL_TOLERANCE_M:
                speed = abs(float(self._real[real[f"{vehicle_name(1)}.wheel[1].v"]]))
                log.warning(
                    "%s's first wheel starts at s = %.3f m, the run plan's at %.3f m (from the "
                    "geometry of train.vehicle = %r): it enters the bridge at analysis time "
                    "%+.3f s instead of 0, and the run ends as much off the last wheel "
                    "leaving", vehicle_name(1), first, self.first_wheel_s, self.vehicle_set,
                    (self.first_wheel_s - first) / max(speed, 1e-9))
        nv = self.n_vehicles
        midpoint = [real[f"bridge.deck_mid.{q}"] for q in ("uz", "ur")]
        ground = [real[f"ground.{q}"] for q in GROUND_OUTPUTS]
        force = np.array([[[real[f"{vehicle_name(m)}.wheel[{k}].F{c}"] for c in "xyz"]
                           for k in range(1, WHEELS + 1)] for m in range(1, nv + 1)],
                         dtype=np.intp).reshape(nv, WHEELS, 3)
        floor = np.full((nv, 2, 3), -1, dtype=np.intp)  # (vehicle, az/ay, point)
        for m in range(1, nv + 1):
            v = vehicle_name(m)
            points = [f"{v}.floor[{p}]" for p in (1, 2, 3)]
            for j, q in enumerate(("az", "ay")):
                if all(f"{p}.{q}" in real for p in points):
                    floor[m - 1, j] = [real[f"{p}.{q}"] for p in points]
                elif f"{v}.floor.{q}" in real:
                    floor[m - 1, j, 1] = real[f"{v}.floor.{q}"]
                # else: a vehicle FMU without floor accelerations, recorded as NaN
        lateral = np.array([[real.get(f"{vehicle_name(m)}.wheelset[{w}].dy", -1)
                             for w in range(1, WHEELSETS + 1)] for m in range(1, nv + 1)],
                           dtype=np.intp).reshape(nv, WHEELSETS)
        self._on = np.array([[boolean[f"{vehicle_name(m)}.wheel[{k}].on_bridge"]
                              for k in range(1, WHEELS + 1)] for m in range(1, nv + 1)],
                            dtype=np.intp).reshape(nv, WHEELS)
        self._floor_known = floor >= 0
        self._lateral_known = lateral >= 0
        # one gather per instant: midpoint (2), ground (3), forces, floor accelerations,
        # wheelset positions
        self._gather = np.concatenate([midpoint, ground, force.ravel(),
                                       np.where(self._floor_known, floor, 0).ravel(),
                                       np.where(self._lateral_known, lateral, 0).ravel()])
        self._split = np.cumsum([2, 3, force.size, floor.size])
        self.sink.declare_static_loads([-self._real[f][:, 2] for f in force])
        rows = self.BLOCK_ROWS
        self._times = np.empty(rows)
        self._rows = np.empty((rows, len(self._gather)))
        self._on_rows = np.empty((rows, nv, WHEELS), dtype=bool)
        self._coupling = np.empty((rows, 2))
        self._count = 0

    def recorded(self, step, time, system, diagnostics) -> None:
        k = self._count
        self._times[k] = time - self.time_offset_s
        self._rows[k] = self._real[self._gather]
        self._on_rows[k] = self._bool[self._on]
        self._coupling[k, 0] = 0 if diagnostics is None else diagnostics.iterations
        self._coupling[k, 1] = (max(diagnostics.residuals) if diagnostics is not None
                                and diagnostics.residuals else 0.0)
        self._count = k + 1
        if self._count == self.BLOCK_ROWS or self.sink.flush_due():
            self._hand_over()

    def finished(self, error) -> None:
        self._hand_over()

    def _hand_over(self) -> None:
        m = self._count
        if not m:
            return
        self._count = 0
        nv = self.n_vehicles
        # copies: the sink may keep the arrays until the run file's next write, and the block
        # buffers are reused for the next instants
        midpoint, ground, force, floor, lateral = np.split(self._rows[:m].copy(), self._split,
                                                           axis=1)
        force = force.reshape(m, nv, WHEELS, 3)
        floor = np.where(self._floor_known, floor.reshape(m, nv, 2, 3), np.nan)
        lateral = np.where(self._lateral_known, lateral.reshape(m, nv, WHEELSETS), np.nan)
        on = self._on_rows[:m].copy()
        vehicles = VehicleSample.of_block(floor, force, on, -force[..., 2] > 0.0, lateral)
        self.sink.append_block(self._times[:m].copy(), midpoint, ground, vehicles,
                               self._coupling[:m, 0].astype(int), self._coupling[:m, 1].copy())


def vehicle_places(cores: int, n_vehicles: int, stack: contextlib.ExitStack
                   ) -> Callable[[int], Callable]:
    """Per vehicle number (1-based) the function that builds its FMU: the class itself for
    the master's process, :meth:`~cosim.master.remote.FmuHost.add` of a worker's; vehicle m
    goes to process (m − 1) mod ``processes`` (0: the master's), so the vehicles on the
    bridge at any time are shared out, with ``processes`` the ``cores`` within
    :func:`~cosim.study.cores.allowed_cores` and no more than the vehicles. The workers
    start here and stop with ``stack``: a caller that starts them before its own set-up
    (:func:`cosim.study.run.run_plan`, before the ground motion and the run file) overlaps
    their start-up with it (a new interpreter and its imports, about 0.8 s, then the FMUs'
    set-up and first initialisation). In a daemonic process (which may not start
    processes) every vehicle stays in it, with a warning."""
    processes = min(allowed_cores(cores), max(n_vehicles, 1))
    if processes > 1 and multiprocessing.current_process().daemon:
        log.warning("solver.cores = %d: this process may not start worker processes "
                    "(it is daemonic); every vehicle FMU runs in it", processes)
        processes = 1
    hosts = [stack.enter_context(FmuHost(f"worker {k}")) for k in range(1, processes)]

    def place(m: int) -> Callable:
        k = (m - 1) % processes
        if k == 0:
            return lambda kind, *args: kind(*args)
        return hosts[k - 1].add
    return place


def run_cosim(plan: RunPlan, motion: GroundMotion | None, sink: RunSink,
              progress: bool = False, observers: Sequence[Observer] = (),
              contact_loss: ContactLossMonitor | None = None,
              vehicle_fmu: VehicleFmu | None = None,
              places: Callable[[int], Callable] | None = None) -> RunSummary:
    """Co-simulate ``plan`` with the project's FMUs, recording into ``sink``.

    Parameters
    ----------
    plan
        The run plan.
    motion
        Ground motion on the run clock, or ``None``.
    sink
        Where the samples go (run time shifted so that τ = 0 at the first vehicle entering).
    progress
        Show a progress bar on standard error.
    observers
        Further observers of the execution.
    contact_loss
        Monitor of contact loss under rigid contact, told the vehicle FMUs' wheel loads
        after every recorded instant (after ``sink``); ``None``: not watched.
    vehicle_fmu
        A vehicle FMU checked against the interface through its mapping
        (:func:`cosim.study.fmus.third_party_vehicle`), run for every vehicle instead of the
        project's, its variables presented under interface names and in SI units; it gets
        the parameters of :data:`cosim.study.fmus.STUDY_PARAMETERS` it declares and the
        interface's optional rail quantities it declares.
    places
        Where each vehicle's FMU runs (:func:`vehicle_places`, with workers started by the
        caller); default: by ``solver.cores``, the workers started here.

    A macro step an FMU rejects (fmi2Discard) is retried in halves down to
    ``solver.retry_min_step_s`` (:class:`~cosim.master.retry.DiscardRetry`); each retry is
    logged and added to the run file's ``/events/retries`` table. The implicit schemes
    return every FMU to the step start from the states they save anyway; the explicit ones
    then save every FMU's state at each macro step (the project's FMUs can get and set
    their states).

    Raises
    ------
    cosim.errors.CosimError
        From the master (a failing FMU, non-finite outputs, non-convergence with policy
        ``raise``, a rejected step that cannot be retried:
        :class:`~cosim.master.retry.DiscardNotRetriedError`, or with retries off
        :class:`~cosim.master.fmu.StepDiscardedError`) or the monitor (policy ``stop``);
        every instant recorded before is in ``sink``.
    """
    bridge_fmu, project_vehicle = project_fmus(WHEELS * plan.n_vehicles)
    s = plan.scenario
    rail: Sequence[str] = RAIL_TO_WHEEL
    if vehicle_fmu is not None:
        declared = vehicle_fmu.study_parameters()
        rail = [q for q in RAIL_TO_WHEEL if vehicle_fmu.declares(f"wheel[1].{q}", "input")]
    min_step = s.solver.retry_min_step
    notes = RejectionNotes()
    with contextlib.ExitStack() as hosts, tempfile.TemporaryDirectory(prefix="cosim_run_") as tmp:
        place = places or vehicle_places(s.solver.cores, plan.n_vehicles, hosts)
        bridge_file = write_bridge_file(bridge_data(s), Path(tmp) / "bridge.toml")
        subsystems = [InProcessSubsystem(GroundSource(motion), "ground"),
                      DiscardNotingFmu(bridge_fmu, "bridge",
                                       {"parameter_file": str(bridge_file),
                                        "integrator": s.bridge.integrator}, notes)]
        start = {"bridge": bridge_start_values(plan)}
        for m in range(1, plan.n_vehicles + 1):
            if vehicle_fmu is None:
                subsystems.append(place(m)(DiscardNotingFmu, project_vehicle, vehicle_name(m),
                                           {"vehicle": s.train.vehicle,
                                            "contact": s.train.contact}, notes))
                start[vehicle_name(m)] = vehicle_start_values(plan, m)
            else:
                vehicle = place(m)(DiscardNotingFmu, vehicle_fmu.path, vehicle_name(m), {},
                                   notes)
                vehicle.present_as(vehicle_fmu.aliases())
                subsystems.append(vehicle)
                start[vehicle_name(m)] = third_party_start_values(plan, m, declared)
        system = CoupledSystem(subsystems, connections(plan.n_vehicles, rail), start,
                               context=s.scenario.name)
        recorder = CosimRecorder(
            sink, plan.n_vehicles, plan.entry_time_s,
            None if vehicle_fmu is None else plan.s_front0_m - plan.front_overhang_m,
            s.train.vehicle)
        watch = ([] if contact_loss is None else
                 [ContactLossObserver(contact_loss, [vehicle_name(m)
                                                     for m in range(1, plan.n_vehicles + 1)])])
        retries = ([] if min_step is None else
                   [RetryRecorder(retry_table(sink.writer), plan.entry_time_s, notes)])
        extra = [ProgressBar(desc=f"{s.scenario.name} {plan.case}")] if progress else []
        execution = Execution(system, scheme(plan, rail),
                              [recorder, *retries, *watch, *extra, *observers],
                              discard=None if min_step is None else DiscardRetry(min_step))
        return execution.run(plan.stop_time_s, plan.step_s)
