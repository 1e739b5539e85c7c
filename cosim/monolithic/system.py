"""The monolithic train–bridge solver: all vehicles and the bridge in one implicit step.

One step from t_n to t_{n+1} solves, for the end-of-step states of the bridge and of every
vehicle and the end-of-step wheel–rail forces F of all wheels on the bridge together,

    bridge:   Newmark step with the rail forces F           →  r(F) (linear in F),
    vehicle:  BDF2 step with the rail motion r under it     →  F_v(r),
    contact:  F = F_v(r(F)).

Each evaluation of an iterate F takes the bridge step with the forces F (exact) and every
vehicle step under the rail motion it returns. Each vehicle step enforces the rigid normal
contact of its wheels with the rail motion given (its normal forces are the Lagrange
multipliers of the constraint of zero relative normal motion, solved inside the step
together with its coordinates) or the Hertz law. What remains is the equality of the forces,
solved by Newton's method on all vehicles' forces at once (one dense linear solve), with the
Jacobian ``I − D·G``: ``G`` the bridge compliance ∂r/∂F (:mod:`cosim.monolithic.compliance`),
``D`` = ∂F_v/∂r of each vehicle by differences (:mod:`cosim.monolithic.sensitivity`). Both
are kept across iterations and steps, with the factors of ``I − D·G``, and refreshed when
new wheels come onto the bridge, when h changes or when the iteration slows (``G`` first,
``D`` if it is still slow): only the residual decides convergence, so a stale matrix costs
iterations, never accuracy. Each Newton step is that of the kept matrix corrected by
secant pairs of the iterates (their force and residual differences,
:class:`~cosim.monolithic.secant.SecantPairs`): in a step's first Newton step the newest
:data:`~cosim.monolithic.secant.KEEP`, of the steps before, in the later ones this step's.
They make the Jacobian exact on the directions taken, for the kept G of earlier contact
points and the kept D of earlier states alike. The
end-of-step bridge state is that of the converged evaluation. See ``docs/monolithic.md``
for why this is the constrained solve of the paper's eqs. 8–11.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from bridge_fmu.model import BridgeModel, BridgeState
from cosim.errors import ConfigurationError, ConvergenceError
from cosim.master.extrapolation import extrapolated
from cosim.monolithic.compliance import NewtonMatrix, RailCompliance, rail_compliance
from cosim.monolithic.contact_map import BridgeContactMap, WheelSet
from cosim.monolithic.secant import KEEP, SecantPairs
from cosim.monolithic.sensitivity import (
    RAIL_COMPONENTS,
    VehicleSensitivity,
    rail_sensitivity,
    unpack_rail,
)
from cosim.monolithic.state import (
    MonolithicOutputs,
    MonolithicState,
    TrainOutputs,
    VehicleOutputs,
)
from vehicle_fmu.batch import BatchStep, VehicleBatch
from vehicle_fmu.contact_data import ContactPoints
from vehicle_fmu.model import WARM_STEP_TOLERANCE, VehicleModel
from vehicle_fmu.state import VehicleState, WheelForces

__all__ = ["MonolithicSystem", "predicted_forces"]

log = logging.getLogger(__name__)

SLOW_RATE = 0.1
"""Refresh the Newton matrix (the compliance first, then the vehicle sensitivities) when the
residual falls by less than this factor in an iteration."""

_UNPREPARED = object()
"""A contact solve's bridge step not yet prepared (:meth:`BridgeModel.prepare_step`)."""


PREDICTOR_ORDER = 2
"""Earlier converged forces kept for the predictor (0, 1 or 2): the degree of the polynomial
through the last forces that starts a step's Newton iteration, lower after a change of step
size. Quadratic: 3.72 → 3.34 iterations a step on the paper case against the last forces
alone (``docs/monolithic.md``)."""


class MonolithicSystem:
    """A bridge and any number of vehicles integrated as one system.

    Parameters
    ----------
    bridge
        The bridge, or None (every vehicle on rigid track).
    vehicles
        The vehicles; vehicle m's wheels are contact points ``8m .. 8m + 7`` of the bridge.
    ground_acc
        Free-field ground acceleration (east, north, up) in G [m/s²] at time t [s], shape (3,).
    tolerance
        Convergence tolerance on the force residual, relative to the largest static wheel
        load.
    max_iterations
        Newton iterations allowed per step.
    bridge_spans
        Per vehicle ``(s_start, s_end)`` [m], the arc lengths along its track line of the
        bridge start and end; default: lines whose origin is the bridge start, ending at
        ``line.s(bridge.params.length)``. Refused without a bridge.

    Notes
    -----
    The same physics objects the FMUs wrap are used unchanged: ``BridgeModel.step`` and
    ``rail_compliance``, ``VehicleModel.step``, ``wheel_points`` and ``equilibrium_state``.
    A wheel is on the bridge (active) when ``s_start <= s <= s_end`` at the end of the step;
    off the bridge it runs on rigid track and loads nothing.
    """

    def __init__(self, bridge: BridgeModel | None, vehicles: Sequence[VehicleModel],
                 ground_acc: Callable[[float], NDArray], tolerance: float = 1e-10,
                 max_iterations: int = 50,
                 bridge_spans: Sequence[tuple[float, float]] | None = None) -> None:
        problems = []
        if not tolerance > 0:
            problems.append(f"tolerance must be positive, got {tolerance!r}")
        if max_iterations < 1:
            problems.append(f"max_iterations must be at least 1, got {max_iterations!r}")
        if not vehicles and bridge is None:
            problems.append("need a bridge or at least one vehicle")
        if bridge is None and bridge_spans is not None:
            problems.append("bridge_spans given without a bridge: every wheel runs on rigid "
                            "track")
        if problems:
            raise ConfigurationError(problems, "monolithic system")
        self.bridge = bridge
        self.vehicles = list(vehicles)
        self.ground_acc = ground_acc
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        length = bridge.params.length if bridge is not None else None
        self.contacts = BridgeContactMap(self.vehicles, bridge_spans, length)
        loads = [v.static_wheel_loads.max() for v in self.vehicles]
        self.force_scale = float(max(loads)) if loads else 1.0
        self.batch = VehicleBatch.of(self.vehicles)
        """The vehicles stepped in one call (:mod:`vehicle_fmu.batch`), or None: one by
        one."""
        self._stacked_positions = all(
            "wheelset_lateral_position" not in vars(v) and type(v).wheelset_lateral_position
            is VehicleModel.wheelset_lateral_position for v in self.vehicles)
        self._alone: dict[int, VehicleBatch] = {}
        self.warm_steps = self.tolerance >= WARM_STEP_TOLERANCE
        """Whether the batch takes a step's evaluations after its first warm (from the last
        results and Newton factors, ``VehicleBatch.step(..., warm=True)``): at tolerances of
        :data:`~vehicle_fmu.model.WARM_STEP_TOLERANCE` and above. Vehicles stepped one by
        one are stepped from scratch."""

    def alone(self, m: int) -> VehicleBatch:
        """Vehicle m as a batch of its own, for the steps of its sensitivities
        (:func:`~cosim.monolithic.sensitivity.rail_sensitivity`), made when first asked
        for."""
        batch = self._alone.get(m)
        if batch is None:
            batch = self._alone[m] = VehicleBatch([self.vehicles[m]])
        return batch

    # -- states ------------------------------------------------------------------------------
    def initial_state(self) -> MonolithicState:
        """Bridge at rest and undeformed, every vehicle in its equilibrium on rigid track,
        t = 0."""
        states = tuple(v.equilibrium_state() for v in self.vehicles)
        forces = [v.wheel_forces(s).force for v, s in zip(self.vehicles, states, strict=True)]
        bridge = self.bridge.initial_state() if self.bridge is not None else None
        return MonolithicState(0.0, 0.0, 0, 0.0, bridge, states,
                               np.concatenate(forces) if forces else np.zeros((0, 3)),
                               (None,) * len(self.vehicles))

    def _end_time(self, state: MonolithicState, h: float) -> tuple[float, float, int]:
        if h == state.h:
            return state.t0 + (state.k + 1) * h, state.t0, state.k + 1
        return state.t + h, state.t, 1

    # -- one step ----------------------------------------------------------------------------
    def step(self, state: MonolithicState, h: float) -> tuple[MonolithicState,
                                                               MonolithicOutputs]:
        """One implicit step of the whole system from ``state.t`` to ``state.t + h``.

        Raises
        ------
        ConvergenceError
            If the force residual is not below the tolerance after ``max_iterations``.
        ValueError, RuntimeError
            From the physics steps (bad input, failed vehicle step, non-finite bridge state).
        """
        if not h > 0:
            raise ValueError(f"step size must be positive, got {h!r}")
        t1, t0, k = self._end_time(state, h)
        acc = np.asarray(self.ground_acc(t1), dtype=float)
        wheels = self.contacts.at(t1)
        solve = _ContactSolve(self, state, float(h), acc, wheels, t1, k)
        found, iterations, residual = solve.run(predicted_forces(state, h))
        history = (state.forces,) + (state.force_history if h == state.h else ())
        new = MonolithicState(t1, t0, k, float(h), found.bridge, found.states(), found.forces,
                              tuple(solve.sensitivity), solve.newton,
                              history[:PREDICTOR_ORDER], solve.pairs)

        def vehicle_outputs() -> tuple[VehicleOutputs, ...]:
            return tuple(VehicleOutputs(wheels.of_vehicle(m), wf,
                                        unpack_rail(found.rails[wheels.slots[m]]))
                         for m, (_, wf) in enumerate(found.steps))

        return new, MonolithicOutputs(t1, vehicle_outputs, found.bridge, iterations, residual,
                                      solve.updates, solve.compliance_updates,
                                      self._train_outputs(found, wheels))

    def _train_outputs(self, found: _Evaluation, wheels: WheelSet) -> TrainOutputs | None:
        """The vehicles' outputs of ``found`` stacked, when the batch stepped them and every
        vehicle's ``wheelset_lateral_position`` is :class:`VehicleModel`'s (else None: a
        caller asks each vehicle)."""
        if found.batch is None or not self._stacked_positions:
            return None
        a, nw = found.batch.arrays, self.batch.n_wheels
        shape = (len(self.vehicles), nw)
        return TrainOutputs(a.force, a.floor, a.in_contact, wheels.active.reshape(shape),
                            self.batch.wheelset_lateral_positions(
                                a.q, found.rails[:, 0].reshape(shape)))


def predicted_forces(state: MonolithicState, h: float) -> NDArray:
    """The start of the contact solve of a step of size ``h`` [s] from ``state``: the
    wheel forces [N] (n_wheels_total, 3) extrapolated to the end of the step by the
    polynomial through ``state.forces`` and ``state.force_history`` (equally spaced by
    ``h``: quadratic with two earlier forces, linear with one;
    :func:`cosim.master.extrapolation.extrapolated`), or ``state.forces`` alone when the step
    size changes. Only the iteration count depends on it: the residual decides
    convergence.
    """
    history = state.force_history if h == state.h else ()
    return extrapolated((state.forces, *history)) if history else state.forces


def _loaded_points(points: ContactPoints) -> ContactPoints:
    """The bridge's view of the points: inactive slots parked at s = 0 on track 1 (as the
    bridge FMU treats inactive slots)."""
    on = points.active  # the points' own checked arrays, and np.where of them
    return ContactPoints.trusted(np.where(on, points.track, 1), np.where(on, points.s, 0.0),
                                 points.v, points.y, on)


class _Evaluation:
    """The subsystems' steps at one iterate of the contact forces.

    Attributes
    ----------
    bridge
        End-of-step bridge state with the iterate as loads (None without a bridge).
    rails
        Rail motion (n, 8) under every wheel from that step (zeros off the bridge).
    forces
        The vehicles' wheel forces F_v (n, 3) [N], vehicle order.
    batch
        The vehicles' steps as one :class:`~vehicle_fmu.batch.BatchStep` (None when they
        were stepped one by one).
    """

    __slots__ = ("_steps", "batch", "bridge", "forces", "rails")

    def __init__(self, bridge: BridgeState | None, rails: NDArray, forces: NDArray,
                 steps: list[tuple[VehicleState, WheelForces]] | None = None,
                 batch: BatchStep | None = None) -> None:
        self.bridge, self.rails, self.forces = bridge, rails, forces
        self._steps, self.batch = steps, batch

    def states(self) -> tuple[VehicleState, ...]:
        """Per vehicle its end-of-step state (from the batch without the wheel forces)."""
        if self._steps is None:
            return tuple(self.batch.state(m) for m in range(self.batch.n_vehicles))
        return tuple(s for s, _ in self._steps)

    @property
    def steps(self) -> list[tuple[VehicleState, WheelForces]]:
        """Per vehicle its end-of-step state and wheel forces under that rail motion (from
        the batch, built when first asked for)."""
        if self._steps is None:
            batch = self.batch
            self._steps = [(batch.state(m), batch.wheel_forces(m))
                           for m in range(batch.n_vehicles)]
        return self._steps


class _ContactSolve:
    """Newton's method on the contact forces of one step (see the module docstring)."""

    def __init__(self, system: MonolithicSystem, state: MonolithicState, h: float,
                 acc: NDArray, wheels: WheelSet, t_end: float, k: int) -> None:
        self.system, self.state, self.h, self.acc = system, state, h, acc
        self.wheels, self.t_end, self.k = wheels, t_end, k
        self.points = _loaded_points(wheels.points)
        self.sensitivity = list(state.sensitivity)
        self.newton = state.newton
        self.pairs = state.secant
        """The secant pairs: the state's, then, after :meth:`run`, those it ended with."""
        self.updates = 0
        self.compliance_updates = 0
        self._fresh_compliance = False
        on = wheels.active if system.bridge is not None else np.zeros(len(wheels.active), bool)
        self.on = on
        self.rows = np.flatnonzero(np.repeat(on, 3))
        self._last_steps: list[tuple[bytes, tuple[VehicleState, WheelForces]] | None] = (
            [None] * len(system.vehicles))
        self._last_batch: _Evaluation | None = None
        self._prepared: object = _UNPREPARED  # a PreparedStep, or None: step_packed
        batch = system.batch
        self.batch = batch if batch is not None and batch.reproduces_steps() else None
        self.warm = self.batch is not None and system.warm_steps
        """Whether a step's evaluations after its first step the vehicles warm."""

    def _evaluate(self, forces: NDArray) -> _Evaluation:
        """The bridge step with ``forces`` (n, 3) on the rails, then every vehicle step under
        the rail motion it gives.

        A vehicle whose rail motion is bitwise that of its last step in this solve (one off
        the bridge: zeros) keeps that step's result (stepped again it would give the same
        result, from scratch, or one within the Newton tolerance, warm). The vehicles are
        stepped in one call when the system has a :class:`~vehicle_fmu.batch.VehicleBatch`
        of them (the same results, bit for bit, from scratch; warm after a step's first
        evaluation with :attr:`MonolithicSystem.warm_steps`).
        """
        end, rails = self._bridge_step(forces)
        batch = self.batch
        if batch is not None:
            last = self._last_batch
            stepped = None
            if last is not None:
                width = batch.n_wheels * RAIL_COMPONENTS
                bits = rails.view(np.int64).reshape(-1, width)
                stepped = np.any(bits != last.rails.view(np.int64).reshape(-1, width),
                                 axis=1)
            found = batch.step(self.state.vehicles, self.h, rails, self.acc, stepped,
                               None if last is None else last.batch, warm=self.warm)
            self._last_batch = _Evaluation(end, rails, found.forces, batch=found)
            return self._last_batch
        steps = []
        for m, v in enumerate(self.system.vehicles):
            rail = rails[self.wheels.slots[m]]
            key = rail.tobytes()
            last = self._last_steps[m]
            if last is None or last[0] != key:
                last = self._last_steps[m] = (key, v.step(self.state.vehicles[m], self.h,
                                                          unpack_rail(rail), self.acc))
            steps.append(last[1])
        f_v = (np.concatenate([wf.force for _, wf in steps]) if steps
               else np.zeros((0, 3)))
        return _Evaluation(end, rails, f_v, steps=steps)

    def _bridge_step(self, forces: NDArray) -> tuple[BridgeState | None, NDArray]:
        """The bridge step with ``forces`` (n, 3) on the active points: end state and rail
        motion (n, 8) (zeros off the bridge)."""
        bridge = self.system.bridge
        if bridge is None:
            return None, np.zeros((len(self.on), RAIL_COMPONENTS))
        # the points' active flags are ``on``: the bridge reads no force of, and gives zero
        # rail motion at, the wheels off the bridge
        if self._prepared is _UNPREPARED:  # the force-independent work once a step
            self._prepared = bridge.prepare_step(self.state.bridge, self.h, self.points,
                                                 self.acc, t_end=self.t_end)
        if self._prepared is None:
            return bridge.step_packed(self.state.bridge, self.h, self.points, forces,
                                      self.acc, t_end=self.t_end)
        end, _, packed = self._prepared.run(forces)
        return end, packed

    def _build_compliance(self) -> RailCompliance:
        """The bridge compliance at this step's points."""
        self.compliance_updates += 1
        self._fresh_compliance = True
        return rail_compliance(self.system.bridge, self.state.bridge, self.h, self.points)

    def _differentiate(self, found: _Evaluation, vehicles: Sequence[int],
                       afresh: bool = False) -> None:
        """Sensitivities of the ``vehicles`` (indices) at the rail motion of ``found``.

        Without ``afresh``, a vehicle with a kept sensitivity of this step size keeps its
        columns and only those of its wheels on the bridge that it does not cover are
        differentiated (a vehicle coming onto the bridge wheelset by wheelset: each
        wheelset's 16 columns once, instead of all its wheels' again at each entry); the
        kept columns are of an earlier state, which costs iterations, never accuracy
        (:attr:`MonolithicState.sensitivity`). ``afresh`` differentiates every wheel on the
        bridge (a slow iteration after a fresh compliance)."""
        for m in vehicles:
            sl = self.wheels.slots[m]
            on = self.on[sl]
            kept = self.sensitivity[m]
            extend = not afresh and kept is not None and kept.h == self.h
            wanted = on & ~kept.wheels if extend else on
            # the differences are of steps from scratch: so is their base (a warm
            # evaluation's forces differ from it within the Newton tolerance)
            base = None if self.warm else found.steps[m][1].force
            matrix = rail_sensitivity(self.system.vehicles[m], self.state.vehicles[m], self.h,
                                      found.rails[sl], self.acc, wanted, base,
                                      None if self.batch is None else self.system.alone(m))
            covered = on
            if extend:  # the kept columns and the new ones
                columns = np.repeat(wanted, RAIL_COMPONENTS)
                merged = kept.matrix.copy()
                merged[:, columns] = matrix[:, columns]
                matrix, covered = merged, kept.wheels | on
            self.sensitivity[m] = VehicleSensitivity(matrix, covered, self.h)
        self.updates += 1

    def _on_bridge(self) -> list[int]:
        """Indices of the vehicles with wheels on the bridge."""
        return [m for m, sl in enumerate(self.wheels.slots) if self.on[sl].any()]

    def _prepare(self, found: _Evaluation) -> None:
        """Newton factors for this step's wheels: the kept ones when they serve, else the
        kept compliance where it covers the wheels (built where not) and the kept
        sensitivities, extended to the wheels they do not cover."""
        if self.newton is not None and self.newton.serves(self.on, self.h, self.sensitivity):
            return
        kept = self.newton.compliance if self.newton is not None else None
        compliance = (kept if kept is not None and kept.covers(self.on, self.h)
                      else self._build_compliance())
        stale = [m for m in self._on_bridge()
                 if self.sensitivity[m] is None
                 or not self.sensitivity[m].covers(self.on[self.wheels.slots[m]], self.h)]
        if stale:
            self._differentiate(found, stale)
        self._factor(compliance)

    def _speed_up(self, found: _Evaluation) -> None:
        """The iteration slowed: rebuild the compliance at this step's points, or, if it was
        built in this step, re-differentiate every vehicle on the bridge at ``found``."""
        if self._fresh_compliance:
            self._differentiate(found, self._on_bridge(), afresh=True)
            self._factor(self.newton.compliance)
        else:
            self._factor(self._build_compliance())

    def _factor(self, compliance: RailCompliance) -> None:
        self.newton = NewtonMatrix.factor(compliance, self.sensitivity, self.wheels.slots,
                                          self.on)

    def _moved(self, forces: NDArray, step: NDArray) -> NDArray:
        """``forces`` (n, 3) minus the Newton ``step`` on the active components."""
        flat = forces.ravel().copy()
        flat[self.rows] -= step
        return flat.reshape(forces.shape)

    def _carried_pairs(self) -> SecantPairs:
        """The state's secant pairs when they are of this step's active components and
        step size, else none."""
        kept = self.pairs
        if kept is not None and kept.serve(self.rows, self.h):
            return kept
        return SecantPairs.empty(self.rows, self.h)

    def run(self, guess: NDArray) -> tuple[_Evaluation, int, float]:
        """Iterate from the force ``guess`` (n, 3); the converged evaluation, the
        iterations and the final residual.

        Every Newton step is the kept matrix's corrected by secant pairs
        (:meth:`SecantPairs.step`; one pair from each evaluation after the first). The
        first, from the predicted forces, takes every pair kept, those of the steps before
        included; the later ones take this step's own alone: they are exact for this step's
        residual, where near the solution the pairs of earlier steps, exact for theirs,
        would hold the iteration to the Jacobian of those steps. Two vehicles over 20 steps
        solved to 1e-10 (the tests' run): 79 iterations, against 89 with every pair at
        every Newton step, 78 with this step's alone, 86 with the kept matrix alone. The
        paper case at 1e-5: 2.336 evaluations a step, against 2.337, and 2.598 with this
        step's alone or the kept matrix alone (its steps of two evaluations have one Newton
        step; ``docs/performance.md``). Pairs of another step size or of other wheels on
        the bridge are not carried.
        """
        sys = self.system
        forces = np.where(self.on[:, None], guess, 0.0)
        found = self._evaluate(forces)
        if not len(self.rows):
            return found, 1, 0.0
        pairs = self._carried_pairs()
        last = np.inf
        step = previous = None
        for iteration in range(1, sys.max_iterations + 1):
            if iteration > 1:
                found = self._evaluate(forces)
            r = (forces - found.forces).ravel()[self.rows]
            if iteration > 1:
                pairs = pairs.added(-step, r - previous)
            residual = float(np.max(np.abs(r))) / sys.force_scale
            log.debug("t = %.6g s, iteration %d: residual %.3e", self.t_end, iteration,
                      residual)
            if residual <= sys.tolerance:
                self.pairs = pairs
                return found, iteration, residual
            if iteration == sys.max_iterations:  # no Newton step that nothing would try
                break
            if iteration == 1:
                self._prepare(found)
            elif residual > SLOW_RATE * last:
                self._speed_up(found)
            last, previous = residual, r
            # the first Newton step with every pair kept, the later ones with this step's
            step, pairs = pairs.step(self.newton, r, iteration > 1,
                                     KEEP if iteration == 1 else iteration - 1)
            forces = self._moved(forces, step)
        raise ConvergenceError(self.k, self.t_end, sys.max_iterations,
                               residual, what="monolithic contact solve")
