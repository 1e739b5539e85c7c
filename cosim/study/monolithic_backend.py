"""The monolithic run of a plan: bridge and vehicles in one implicit step
(:class:`cosim.monolithic.MonolithicSystem`), recorded in the same run-file layout as the
co-simulation.

The physics objects are built exactly as the FMUs build them: the bridge from the same
parameter data and Rayleigh damping (targets 1.5 and 10 Hz, the bridge FMU's defaults), each
vehicle on the plan's track line with its front end at ``s_front0 − (m − 1)·spacing``.

A failing vehicle step is reported as the co-simulation reports a failing vehicle FMU: a
:class:`~cosim.errors.SubsystemError` naming the vehicle instance (``vehicle_MM``), the call
(``step``), the time and the physics error, chained to it. As in the co-simulation, such
a step is retried in halves down to ``solver.retry_min_step_s`` (the monolithic step is
pure, so the retry starts from the state it was given) and every retry is recorded in the
run file's ``/events/retries`` table (:mod:`cosim.study.retries`).
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from bridge_fmu.damping import RayleighDamping
from bridge_fmu.model import BridgeModel
from cosim.errors import ConfigurationError, ConvergenceError, SubsystemError
from cosim.ground_motion import GroundMotion
from cosim.interrupts import DeferredInterrupt
from cosim.results import vehicle_group
from cosim.results.events import RetryEvent
from cosim.results.layout import WHEELS_PER_VEHICLE
from cosim.study.contact_loss import ContactLossMonitor
from cosim.study.ground import ground_acceleration
from cosim.study.retries import retry_table, step_in_halves
from cosim.study.setup import RunPlan
from cosim.study.signals import RunSink, VehicleSample
from vehicle_fmu.batch import reproduces_model_step
from vehicle_fmu.model import VehicleModel

if TYPE_CHECKING:  # the solver's package is imported when a run uses it
    from cosim.monolithic.state import TrainOutputs

log = logging.getLogger(__name__)

DAMPING_TARGETS_HZ = (1.5, 10.0)
"""Frequencies at which the Rayleigh damping reaches the scenario's ratio (as the FMU)."""


def _monolithic_module():
    try:
        return importlib.import_module("cosim.monolithic")
    except ImportError as exc:
        raise ConfigurationError(
            [f"the monolithic solver (cosim.monolithic) is not available: {exc}"],
            "solver.kind = 'monolithic'") from None


def bridge_model(plan: RunPlan) -> BridgeModel:
    """The bridge of ``plan`` as the bridge FMU builds it."""
    b = plan.scenario.bridge
    damping = RayleighDamping((b.damping_ratio,) * 2, DAMPING_TARGETS_HZ)
    return BridgeModel(plan.bridge, integrator=b.integrator, n_modes=b.n_modes,
                       cutoff_hz=b.cutoff_hz, ec8_traffic_mass=plan.case == "ec8-mass",
                       damping=damping)


@reproduces_model_step  # its step only renames the errors: the solver may batch it
class VehicleInstance(VehicleModel):
    """A :class:`~vehicle_fmu.model.VehicleModel` with the instance name of its vehicle,
    which names it when a step fails.

    Parameters
    ----------
    instance
        Instance name, ``vehicle_MM`` (as the co-simulation's vehicle FMU).
    *args, **kwargs
        As :class:`~vehicle_fmu.model.VehicleModel`.
    """

    def __init__(self, instance: str, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.instance = instance

    def step(self, state, h, rail=None, ground_acc=None, **options):
        """:meth:`VehicleModel.step <vehicle_fmu.model.VehicleModel.step>`.

        Raises
        ------
        SubsystemError
            The physics step raised ``ValueError`` or ``RuntimeError``: names the instance,
            ``step``, the end-of-step time t + h [s] and the error (chained).
        """
        try:
            return super().step(state, h, rail, ground_acc, **options)
        except (ValueError, RuntimeError) as exc:
            if isinstance(exc, SubsystemError):
                raise
            raise SubsystemError(self.instance, "step", state.t + h,
                                 f"{type(exc).__name__}: {exc}") from exc


def vehicle_models(plan: RunPlan) -> list[VehicleInstance]:
    """The vehicles of ``plan`` on its track line, front of the train first, named
    ``vehicle_01``, ``vehicle_02``, ..."""
    line = plan.vehicle_line()
    start = plan.line_bridge_start_m
    sc = plan.scenario
    return [VehicleInstance(vehicle_group(m + 1), plan.vehicle, line, plan.speed_mps,
                            start + plan.s_front0_m - m * sc.train.spacing_m,
                            contact=sc.train.contact, conicity=sc.track.conicity,
                            friction=sc.train.friction, track_index=plan.track_index)
            for m in range(plan.n_vehicles)]


def _vehicle_sample(out, vehicle: VehicleModel, state) -> VehicleSample:
    wheel = out.forces
    floor = np.asarray(wheel.floor_acceleration, dtype=float)
    return VehicleSample(carbody_az=floor[:, 1], carbody_ay=floor[:, 0],
                         force=np.asarray(wheel.force), on_bridge=np.asarray(out.points.active),
                         contact=np.asarray(wheel.in_contact),
                         wheelset_dy=vehicle.wheelset_lateral_position(state, out.rail))


def monolithic_system(plan: RunPlan, motion: GroundMotion | None):
    """The :class:`~cosim.monolithic.MonolithicSystem` of ``plan`` under ``motion`` (its
    ``bridge`` and ``vehicles`` those of :func:`bridge_model` and :func:`vehicle_models`),
    the contact solve to ``solver.contact_tolerance`` in at most ``max(solver.max_iterations,
    50)`` Newton iterations."""
    mono = _monolithic_module()
    vehicles = vehicle_models(plan)
    start = plan.line_bridge_start_m
    spans = [(start, start + plan.bridge_track_length_m)] * len(vehicles)
    s = plan.scenario.solver
    return mono.MonolithicSystem(bridge_model(plan), vehicles,
                                 lambda t: ground_acceleration(motion, t),
                                 tolerance=s.contact_tolerance,
                                 max_iterations=max(s.max_iterations, 50), bridge_spans=spans)


def run_monolithic(plan: RunPlan, motion: GroundMotion | None, sink: RunSink,
                   progress: bool = False, contact_loss: ContactLossMonitor | None = None
                   ) -> None:
    """Run ``plan`` with the monolithic solver, recording into ``sink`` (run time shifted so
    that τ = 0 when the first vehicle enters the bridge).

    ``contact_loss`` (or ``None``: not watched) is told the wheel loads of every recorded
    instant after ``sink``. A step in which a vehicle step fails is retried in halves down
    to ``solver.retry_min_step_s`` (:func:`~cosim.study.retries.step_in_halves`), each
    retry logged and recorded in ``/events/retries``. Raises
    :class:`~cosim.errors.SubsystemError` (a vehicle step failed, with retries off),
    :class:`~cosim.master.retry.DiscardNotRetriedError` (it failed down to the minimum step),
    :class:`~cosim.errors.ConvergenceError` (the contact solve did not converge) or
    :class:`~cosim.study.contact_loss.ContactLossError` (policy ``stop``); every instant
    recorded before is in ``sink``."""
    system = monolithic_system(plan, motion)
    bridge, vehicles = system.bridge, system.vehicles
    start = plan.line_bridge_start_m
    s = plan.scenario.solver
    state = system.initial_state()
    sink.declare_static_loads([v.wheel_forces(st).vertical_load
                               for v, st in zip(vehicles, state.vehicles, strict=True)])
    offset, h = plan.entry_time_s, plan.step_s
    min_step = s.retry_min_step
    record_retry = None if min_step is None else retry_table(sink.writer)

    recorder = _BlockRecorder(sink, len(vehicles))

    def record(t: float, bridge_state, outputs, states,
               retries: Sequence[RetryEvent] = (), train: TrainOutputs | None = None) -> None:
        midpoint = bridge.midpoint_motion(bridge_state)[:2]
        ground = ground_acceleration(motion, t)
        if train is not None:  # the vehicles' outputs stacked: one copy each
            recorder.add_train(t - offset, midpoint, ground, train)
            loads, on = -train.force[..., 2], train.on_bridge
        else:
            samples = [_vehicle_sample(o, v, st)
                       for o, v, st in zip(outputs, vehicles, states, strict=True)]
            recorder.add(t - offset, midpoint, ground, samples)
            loads, on = [v.vertical_load for v in samples], [v.on_bridge for v in samples]
        for event in retries:
            record_retry(event)
        if contact_loss is not None:
            contact_loss.check(t, loads, on)

    with DeferredInterrupt() as interrupt:
        try:
            initial = [_initial_outputs(v, st, start, plan.bridge_track_length_m)
                       for v, st in zip(vehicles, state.vehicles, strict=True)]
            record(0.0, state.bridge, initial, state.vehicles)
            steps = range(1, plan.n_steps + 1)
            if progress:
                from tqdm import tqdm

                steps = tqdm(steps,
                             desc=f"{plan.scenario.scenario.name} {plan.case} (monolithic)")
            for n in steps:
                interrupt.check()  # Ctrl-C taken between steps
                rejected: list = []
                try:
                    state, outputs = step_in_halves(system.step, state, h, min_step, rejected)
                except ConvergenceError as exc:
                    if exc.step == n:
                        raise
                    # the system counts its steps from its last change of step size (a
                    # retry's halves): the run's error names the macro step
                    raise ConvergenceError(n, exc.time, exc.iterations, exc.residual,
                                           what=exc.what) from exc
                train = outputs.train  # recorded at once; else each vehicle's outputs
                record(outputs.t, outputs.bridge, () if train is not None else outputs.vehicles,
                       state.vehicles,
                       [RetryEvent(n, t - offset, t, size, exc.instance, str(exc))
                        for t, size, exc in rejected], train)
        finally:  # every instant recorded reaches the sink, also when the run fails
            recorder.hand_over()


class _BlockRecorder:
    """The instants of a monolithic run gathered into blocks, handed to a :class:`RunSink`
    as one ``append_block`` when the run file is about to write (its flush interval has
    passed), when the block is full, and at the end (as the co-simulation's recorder):
    the same samples as one ``append`` per instant, without its per-signal conversions."""

    BLOCK_ROWS = 256

    def __init__(self, sink: RunSink, n_vehicles: int) -> None:
        rows = self.BLOCK_ROWS
        self.sink = sink
        self._times = np.empty(rows)
        self._midpoint = np.empty((rows, 2))
        self._ground = np.empty((rows, 3))
        self._floor = np.empty((rows, n_vehicles, 2, 3))  # (vertical, lateral) × 3 points
        wheels = WHEELS_PER_VEHICLE
        self._force = np.empty((rows, n_vehicles, wheels, 3))
        self._on = np.empty((rows, n_vehicles, wheels), dtype=bool)
        self._contact = np.empty((rows, n_vehicles, wheels), dtype=bool)
        self._lateral = np.empty((rows, n_vehicles, wheels // 2))
        self._count = 0

    def add(self, time_s: float, midpoint, ground, samples: Sequence[VehicleSample]) -> None:
        """One instant: analysis time τ [s], deck-midpoint (vertical, radial) displacement
        [m], ground acceleration [m/s²] and one sample per vehicle."""
        k = self._instant(time_s, midpoint, ground)
        for v, sample in enumerate(samples):
            self._floor[k, v, 0] = sample.carbody_az
            self._floor[k, v, 1] = sample.carbody_ay
            self._force[k, v] = sample.force
            self._on[k, v] = sample.on_bridge
            self._contact[k, v] = sample.contact
            self._lateral[k, v] = sample.wheelset_dy
        self._next()

    def add_train(self, time_s: float, midpoint, ground, train: TrainOutputs) -> None:
        """One instant as :meth:`add`, the vehicles' values from their stacked outputs."""
        k = self._instant(time_s, midpoint, ground)
        floor = train.floor_acceleration  # (nv, 3 points, lateral / vertical)
        self._floor[k, :, 0] = floor[:, :, 1]
        self._floor[k, :, 1] = floor[:, :, 0]
        self._force[k] = train.force
        self._on[k] = train.on_bridge
        self._contact[k] = train.in_contact
        self._lateral[k] = train.wheelset_dy
        self._next()

    def _instant(self, time_s: float, midpoint, ground) -> int:
        """Write an instant's time and bridge values; its row."""
        k = self._count
        self._times[k] = time_s
        self._midpoint[k] = midpoint
        self._ground[k] = ground
        return k

    def _next(self) -> None:
        """Count the instant just written; hand the block over when due."""
        self._count += 1
        if self._count == self.BLOCK_ROWS or self.sink.flush_due():
            self.hand_over()

    def hand_over(self) -> None:
        """Append the instants gathered so far to the sink (copies: the sink may keep them
        until the run file's next write, and the buffers are reused)."""
        m = self._count
        if not m:
            return
        self._count = 0
        floor, force = self._floor[:m].copy(), self._force[:m].copy()
        on, contact = self._on[:m].copy(), self._contact[:m].copy()
        vehicles = VehicleSample.of_block(floor, force, on, contact, self._lateral[:m].copy())
        self.sink.append_block(self._times[:m].copy(), self._midpoint[:m].copy(),
                               self._ground[:m].copy(), vehicles, np.ones(m, dtype=int),
                               np.zeros(m))


class _Initial:
    """Vehicle outputs at t = 0 (equilibrium on rigid track) in the shape of the solver's."""

    rail = None  # rigid track

    def __init__(self, points, forces) -> None:
        self.points, self.forces = points, forces


def _initial_outputs(vehicle: VehicleModel, state, s_start: float, length: float) -> _Initial:
    from dataclasses import replace

    points = vehicle.wheel_points(0.0)
    on = (points.s >= s_start) & (points.s <= s_start + length)
    return _Initial(replace(points, active=on), vehicle.wheel_forces(state))
