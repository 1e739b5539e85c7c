"""The monolithic train–bridge solver: all vehicles and the bridge in one implicit step.

One step from t_n to t_{n+1} solves, for the end-of-step states of the bridge and of every
vehicle and the end-of-step wheel–rail forces F of all wheels on the bridge together,

    bridge:   Newmark step with the rail forces F           →  r(F) = r_free + G·F (exact),
    vehicle:  BDF2 step with the rail motion r under it     →  F_v(r),
    contact:  F = F_v(r(F)).

The bridge is linear, so it is condensed exactly onto F (:mod:`cosim.monolithic.compliance`).
Each vehicle step enforces the rigid normal contact of its wheels with the rail motion given
(its normal forces are the Lagrange multipliers of the constraint of zero relative normal
motion, solved inside the step together with its coordinates) or the Hertz law. What remains
is the equality of the forces, solved by Newton's method on all vehicles' forces at once
(one dense linear solve), with the Jacobian ``I − D·G``: ``G`` the bridge compliance,
``D`` = ∂F_v/∂r of each vehicle by differences (:mod:`cosim.monolithic.sensitivity`), reused
across iterations and steps and refreshed when the iteration slows. See ``docs/monolithic.md``
for why this is the constrained solve of the paper's eqs. 8–11 in condensed form.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from bridge_fmu.model import BridgeModel
from cosim.errors import ConfigurationError, ConvergenceError
from cosim.monolithic.compliance import CondensedBridge, condense_bridge
from cosim.monolithic.contact_map import BridgeContactMap, WheelSet
from cosim.monolithic.sensitivity import (
    RAIL_COMPONENTS,
    VehicleSensitivity,
    rail_sensitivity,
    unpack_rail,
)
from cosim.monolithic.state import MonolithicOutputs, MonolithicState, VehicleOutputs
from vehicle_fmu.contact_data import ContactPoints
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.state import VehicleState, WheelForces

__all__ = ["MonolithicSystem"]

log = logging.getLogger(__name__)

SLOW_RATE = 0.1
"""Refresh the vehicle sensitivities when the residual falls by less than this factor."""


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
        ``line.s(bridge.params.length)``.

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
        bridge_points = _loaded_points(wheels.points)
        condensed = None
        if self.bridge is not None and wheels.active.any():
            condensed = condense_bridge(self.bridge, state.bridge, h, bridge_points, acc, t1)
        solve = _ContactSolve(self, state, h, acc, wheels, condensed)
        vehicles, forces, rails, iterations, residual = solve.run(state.forces)
        loads = np.where(wheels.active[:, None], forces, 0.0)
        bridge = None
        if self.bridge is not None:
            bridge, _ = self.bridge.step(state.bridge, h, bridge_points, loads, acc, t_end=t1)
        new = MonolithicState(t1, t0, k, float(h), bridge, tuple(s for s, _ in vehicles),
                              forces, solve.sensitivity)
        outputs = tuple(
            VehicleOutputs(wheels.of_vehicle(m), wf, unpack_rail(rails[wheels.slots[m]]))
            for m, (_, wf) in enumerate(vehicles))
        return new, MonolithicOutputs(t1, outputs, bridge, iterations, residual,
                                      solve.updates)


def _loaded_points(points: ContactPoints) -> ContactPoints:
    """The bridge's view of the points: inactive slots parked at s = 0 on track 1 (as the
    bridge FMU treats inactive slots)."""
    on = points.active
    return ContactPoints(np.where(on, points.track, 1), np.where(on, points.s, 0.0),
                         points.v, points.y, on)


class _ContactSolve:
    """Newton's method on the contact forces of one step (see the module docstring)."""

    def __init__(self, system: MonolithicSystem, state: MonolithicState, h: float,
                 acc: NDArray, wheels: WheelSet, condensed: CondensedBridge | None) -> None:
        self.system, self.state, self.h, self.acc = system, state, h, acc
        self.wheels, self.condensed = wheels, condensed
        self.sensitivity = list(state.sensitivity)
        self.updates = 0
        on = wheels.active if condensed is not None else np.zeros(len(wheels.active), bool)
        self.on = on
        self.rows = np.flatnonzero(np.repeat(on, 3))
        self.cols = np.flatnonzero(np.repeat(on, RAIL_COMPONENTS))
        self._lu = None
        self._last_steps: list[tuple[bytes, tuple[VehicleState, WheelForces]] | None] = (
            [None] * len(system.vehicles))

    def _evaluate(self, forces: NDArray) -> tuple[list[tuple[VehicleState, WheelForces]],
                                                  NDArray, NDArray]:
        """Step every vehicle under the rail motion of ``forces``; (steps, F_v, rail).

        A vehicle whose rail motion is bitwise that of its last step in this solve (one off
        the bridge: zeros) keeps that step's result: the step is a function of its start
        state and inputs only.
        """
        n = len(self.on)
        rails = (self.condensed.rail(np.where(self.on[:, None], forces, 0.0))
                 if self.condensed is not None else np.zeros((n, RAIL_COMPONENTS)))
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
        return steps, f_v, rails

    def _refresh(self, rails: NDArray, steps) -> None:
        """Differentiate every vehicle with wheels on the bridge; refactor I − D·G."""
        sys = self.system
        blocks = []
        for m, v in enumerate(sys.vehicles):
            sl = self.wheels.slots[m]
            on = self.on[sl]
            if on.any():
                matrix = rail_sensitivity(v, self.state.vehicles[m], self.h, rails[sl],
                                          self.acc, on, steps[m][1].force)
                self.sensitivity[m] = VehicleSensitivity(matrix, on, self.h)
            blocks.append(self._matrix(m))
        self.updates += 1
        self._factor(blocks)

    def _matrix(self, m: int) -> NDArray:
        v = self.system.vehicles[m]
        stored = self.sensitivity[m]
        if stored is None:
            return np.zeros((3 * v.n_wheels, RAIL_COMPONENTS * v.n_wheels))
        return stored.matrix

    def _factor(self, blocks: list[NDArray]) -> None:
        """LU factors of I − D·G on the wheels on the bridge, D = diag(blocks) formed one
        vehicle's rows at a time (D is block diagonal)."""
        g = self.condensed.compliance
        g_on = g[:, self.rows]
        dg = np.empty((len(self.rows), len(self.rows)))
        row = 0
        for m, block in enumerate(blocks):
            sl = self.wheels.slots[m]
            on = self.on[sl]
            if not on.any():
                continue
            local_rows = np.flatnonzero(np.repeat(on, 3))
            local_cols = np.flatnonzero(np.repeat(on, RAIL_COMPONENTS))
            cols = RAIL_COMPONENTS * sl.start + local_cols
            dg[row:row + len(local_rows)] = block[local_rows][:, local_cols] @ g_on[cols]
            row += len(local_rows)
        self._lu = scipy.linalg.lu_factor(np.eye(len(self.rows)) - dg)

    def _usable(self) -> bool:
        """Whether every stored sensitivity covers this step's wheels and step size."""
        for m, stored in enumerate(self.sensitivity):
            on = self.on[self.wheels.slots[m]]
            if on.any() and (stored is None or not stored.covers(on, self.h)):
                return False
        return True

    def run(self, guess: NDArray):
        """Iterate from the force ``guess`` (n, 3); (steps, forces, rails, iterations,
        residual) of the converged evaluation."""
        sys = self.system
        forces = np.where(self.on[:, None], guess, 0.0)
        if not len(self.rows):
            steps, f_v, rails = self._evaluate(forces)
            return steps, f_v, rails, 1, 0.0
        if self._usable():
            self._factor([self._matrix(m) for m in range(len(sys.vehicles))])
        last = np.inf
        for iteration in range(1, sys.max_iterations + 1):
            steps, f_v, rails = self._evaluate(forces)
            r = (forces - f_v).ravel()[self.rows]
            residual = float(np.max(np.abs(r))) / sys.force_scale
            log.debug("t = %.6g s, iteration %d: residual %.3e", self.state.t + self.h,
                      iteration, residual)
            if residual <= sys.tolerance:
                return steps, f_v, rails, iteration, residual
            if self._lu is None or residual > SLOW_RATE * last:
                self._refresh(rails, steps)
            last = residual
            flat = forces.ravel().copy()
            flat[self.rows] -= scipy.linalg.lu_solve(self._lu, r)
            forces = flat.reshape(forces.shape)
        raise ConvergenceError(self.state.k + 1, self.state.t + self.h, sys.max_iterations,
                               residual, what="monolithic contact solve")
