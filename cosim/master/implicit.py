"""Implicit (iterative) coupling with rollback: Jacobi or Gauss–Seidel iterations.

Every subsystem's state is saved at the start of a macro step; each re-iteration restores it.
When a subsystem rejects the step (fmi2Discard), every subsystem is restored to the step start
before the error propagates, so the step can be retried (:mod:`cosim.master.retry`).
The coupling vector ``x`` is every connected Real input; one iteration maps it to ``H(x)``
(in Gauss–Seidel order, inputs fed by subsystems already stepped in the iteration take the
fresh values). An :class:`~cosim.master.acceleration.Acceleration` proposes the next ``x``;
:meth:`ImplicitScheme.interface_jacobian` gives ``H'`` to interface Newton.

A subsystem whose inputs (Real, Integer and Boolean) are bitwise those of its last step in
the current macro step is not restored and stepped again (``skip_unchanged``): its outputs
and end-of-step state are those of that step. This holds for any FMU that honours state
restoration (the same state and inputs give the same outputs, or, for a vehicle FMU taking
warm steps, outputs within its Newton tolerance of them: the step kept is one of those); in
a train–bridge run it is every vehicle not yet on the bridge (its rail inputs stay zero) and
the ground source.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Sequence

import numpy as np

from cosim.errors import ConfigurationError, ConvergenceError
from cosim.master.acceleration import Acceleration, NoAcceleration
from cosim.master.convergence import ConvergenceCheck, ConvergenceMeasure
from cosim.master.coupling import Block, CoupledSystem, SweepInputs, gauss_seidel_order
from cosim.master.rejection import StepRejectedError
from cosim.master.schemes import POLICIES, Scheme, StepDiagnostics
from cosim.master.variables import VariableType

log = logging.getLogger(__name__)
REAL = VariableType.REAL
DISCRETE = (VariableType.INTEGER, VariableType.BOOLEAN)
_STALE = b"stepped; inputs not compared"
"""Marks a subsystem stepped in this macro step that must be restored and stepped again."""


class ImplicitScheme(Scheme):
    """Iterative coupling with rollback (Jacobi when ``gauss_seidel`` is false).

    Parameters
    ----------
    gauss_seidel
        Serial (True) or parallel (False) evaluation of one iteration.
    acceleration
        An :class:`~cosim.master.acceleration.Acceleration` (plain iteration by default).
    measures
        Convergence measures; inputs none selects use ``default_measure``.
    default_measure
        Measure of the unselected inputs (relative, 1e-6 by default).
    min_iterations, max_iterations
        Bounds on the iterations per macro step.
    policy
        ``raise`` (ConvergenceError), ``warn`` (log a warning) or ``accept``, when a step does
        not converge within ``max_iterations``.
    fd_step
        Relative finite-difference step of the interface Jacobian.
    skip_unchanged
        Re-iterations leave a subsystem whose inputs did not change since its last step in
        the macro step at that step's end (no restore, no step); see the module docstring.
        ``False`` steps every subsystem in every iteration.
    order, extrapolation, interpolate_inputs
        As for the explicit schemes (order: Gauss–Seidel only).
    """

    implicit = True

    def __init__(self, gauss_seidel: bool = False, acceleration: Acceleration | None = None,
                 measures: Sequence[ConvergenceMeasure] = (),
                 default_measure: ConvergenceMeasure | None = None, min_iterations: int = 1,
                 max_iterations: int = 50, policy: str = "raise", fd_step: float = 1e-6,
                 skip_unchanged: bool = True, order: Sequence[str] | None = None,
                 extrapolation: int = 0, interpolate_inputs: bool = False) -> None:
        super().__init__(order, extrapolation, interpolate_inputs)
        problems = []
        if policy not in POLICIES:
            problems.append(f"non-convergence policy {policy!r} is not one of {POLICIES}")
        if not 1 <= min_iterations <= max_iterations:
            problems.append(f"need 1 <= min_iterations ({min_iterations}) <= max_iterations "
                            f"({max_iterations})")
        if problems:
            raise ConfigurationError(problems, "implicit scheme")
        self.gauss_seidel = gauss_seidel
        self.name = "implicit " + ("gauss-seidel" if gauss_seidel else "jacobi")
        self.acceleration = acceleration or NoAcceleration()
        self.measures = list(measures)
        self.default_measure = default_measure
        self.min_iterations, self.max_iterations = min_iterations, max_iterations
        self.policy = policy
        self.fd_step = fd_step
        self.skip_unchanged = skip_unchanged
        self.skipped = 0
        """Subsystem evaluations skipped because their inputs had not changed (whole run)."""

    def initialize(self, system: CoupledSystem) -> None:
        refused = [s.name for s in system.subsystems if not s.capabilities.can_get_and_set_state]
        if refused:
            raise ConfigurationError(
                [f"{n}: cannot get and set its state (canGetAndSetFMUstate is false); an "
                 "implicit scheme needs rollback" for n in refused], self.name)
        super().initialize(system)
        names = [s.name for s in system.subsystems]
        if self.gauss_seidel:
            names = self.order_names or gauss_seidel_order(names, system.connections)
        self.order = [system.index[n] for n in names]
        self.forward = (system.forward_mask(self.order) if self.gauss_seidel
                        else np.zeros(system.n_coupled, dtype=bool))
        self.check = ConvergenceCheck(self.measures, system.input_names[REAL],
                                      self.default_measure)
        # per subsystem: its inputs in a sweep (gathered, compared) with the indices prepared
        self._sweep = [SweepInputs(system, block, self.forward) for block in system.blocks]
        self._discrete = [(system.inputs[k], system.outputs[k], system.source[k])
                          for k in DISCRETE if len(system.inputs[k])]
        self._overlapped = [s.asynchronous and not self.stepper.interpolating[i]
                            for i, s in enumerate(system.subsystems)]
        # per subsystem: the subsystems whose outputs it reads
        self._feeds = [frozenset(int(j) for k in system.source_subsystem
                                 for j in system.source_subsystem[k][block.inputs[k]])
                       for block in system.blocks]
        self._groups = self._independent_groups()
        # per group: its members' inputs written at once where their blocks adjoin (the
        # vehicles of a train), else None (each member's written before its step)
        self._group_sweeps = [self._joint_sweep(started + own) for started, own in self._groups]
        self.acceleration.initialize(system.n_coupled, self.check.scale, self)

    def _joint_sweep(self, members: list[int]) -> SweepInputs | None:
        """The inputs of ``members`` (none reads another's outputs) as one block's: their
        blocks' slices of every type one after the other; None for one member or where they
        do not adjoin. Writing them at once writes what each member's would, in one gather
        and one copy instead of a pair per member."""
        if len(members) < 2:
            return None
        blocks = [self.system.blocks[i] for i in members]
        joint: dict[VariableType, slice] = {}
        for kind in blocks[0].inputs:
            parts = sorted((b.inputs[kind] for b in blocks), key=lambda sl: sl.start)
            if any(a.stop != b.start for a, b in itertools.pairwise(parts)):
                return None
            joint[kind] = slice(parts[0].start, parts[-1].stop)
        return SweepInputs(self.system, Block({}, joint), self.forward)

    def _independent_groups(self) -> list[tuple[list[int], list[int]]]:
        """The sweep order cut into runs of consecutive subsystems none of which reads the
        outputs of another in its run (Jacobi: one run), each as ``(asynchronous, own)``
        indices in sweep order; without asynchronous subsystems, one run a subsystem (the
        sweep in order)."""
        if not any(self._overlapped):
            return [([], [i]) for i in self.order]
        groups: list[list[int]] = []
        for i in self.order:
            if groups and not (self.gauss_seidel and any(j in self._feeds[i]
                                                         for j in groups[-1])):
                groups[-1].append(i)
            else:
                groups.append([i])
        return [([i for i in g if self._overlapped[i]], [i for i in g if not self._overlapped[i]])
                for g in groups]

    # -------------------------------------------------------------- one iteration
    def _evaluate(self, x: np.ndarray, t: float, h: float) -> np.ndarray:
        """One iteration: every subsystem stepped from the step start with the inputs of
        ``x`` (Jacobi) or of the sweep (Gauss–Seidel), those with unchanged inputs skipped.

        Asynchronous subsystems (FMUs in other processes, :mod:`cosim.master.remote`) run
        while the master steps its own: the sweep order is cut into groups of consecutive
        subsystems none of which reads another's outputs (:meth:`_independent_groups`; in a
        train–bridge run the ground, the vehicles, the bridge); in each group the
        asynchronous steps are started first, then the master's own are taken, and a
        started step is finished when a later group reads its outputs (Gauss–Seidel) or at
        the end of the sweep. Each subsystem gets the inputs the sweep in order gives it (no
        member of a group reads another's outputs), so the results do not depend on where
        the subsystems run.
        """
        sys = self.system
        gauss_seidel, skip_unchanged = self.gauss_seidel, self.skip_unchanged
        if not gauss_seidel:
            sys.inputs[REAL][:] = x
            sys.transfer_discrete()
        sweep, stepped, states = self._sweep, self._stepped, self._states
        subsystems, stepper, feeds = sys.subsystems, self.stepper, self._feeds
        pending: list[int] = []
        current = None
        try:
            for (started, own), joint in zip(self._groups, self._group_sweeps, strict=True):
                if pending and gauss_seidel:
                    waited = [j for j in pending
                              if any(j in feeds[i] for i in started + own)]
                    for j in waited:
                        current = j
                        stepper.finish(j)
                        pending.remove(j)
                if gauss_seidel and joint is not None:
                    joint.apply(x)
                for overlapped, members in ((True, started), (False, own)):
                    for i in members:
                        current = i
                        block_inputs = sweep[i]
                        if gauss_seidel and joint is None:
                            block_inputs.apply(x)
                        inputs = block_inputs.key() if skip_unchanged else _STALE
                        last = stepped[i]
                        restore = None
                        if last is not None:
                            if last is not _STALE and last == inputs:
                                self.skipped += 1
                                continue
                            restore = states[i]
                        if overlapped:
                            stepper.start(i, t, h, restore)
                            pending.append(i)
                        else:
                            if restore is not None:
                                subsystems[i].restore_state(restore)
                            stepper.advance(i, t, h)
                        stepped[i] = inputs
            while pending:
                current = pending[0]
                stepper.finish(current)
                pending.pop(0)
        except BaseException as exc:
            if not pending:
                raise
            raise self._first_error(current, exc, pending) from None
        self._check_outputs(t + h, self.order)
        return sys.coupled_inputs()

    def _first_error(self, failing: int | None, error: BaseException,
                     pending: list[int]) -> BaseException:
        """The error a sweep in order would have met first: ``error`` of subsystem
        ``failing``, or that of a started step (in ``pending``, each waited for here, its
        outputs not read) of a subsystem before it in the order. In the master's process
        the subsystems after a failing one are not stepped: the errors of their started
        steps are dropped."""
        rank = {i: k for k, i in enumerate(self.order)}
        first = (rank.get(failing, len(rank)), error)
        for j in pending:
            if j == failing:
                continue
            try:
                found = self.system.subsystems[j].abandon_advance()
            except BaseException as exc:  # its worker is gone, say
                found = exc
            if found is not None and rank[j] < first[0]:
                first = (rank[j], found)
        return first[1]

    def _discrete_settled(self) -> bool:
        """True when every Integer and Boolean input equals its source's current output."""
        return all(inputs.tobytes() == outputs.take(source).tobytes()
                   for inputs, outputs, source in self._discrete)

    def step(self, n: int, t: float, h: float) -> StepDiagnostics:
        sys = self.system
        self._start()
        self._t, self._h = t, h
        self._states = [s.save_state() for s in sys.subsystems]
        # per subsystem: None (at the step start), else the inputs of its last step in this
        # macro step (or _STALE: stepped, re-step it whatever its inputs)
        self._stepped: list[bytes | None] = [None] * len(sys.subsystems)
        try:
            x = self._predictor()
            self.check.start_step()
            self.acceleration.start_step()
            converged, values = False, []
            for k in range(1, self.max_iterations + 1):
                x_tilde = self._evaluate(x, t, h)
                values = self.check.values(x, x_tilde)
                converged = self.check.converged(values) and self._discrete_settled()
                if (converged and k >= self.min_iterations) or k == self.max_iterations:
                    break
                x = self.acceleration.update(x, x_tilde)
            self.acceleration.end_step(k, converged)
        except StepRejectedError:  # leave every subsystem at t, so the step can be retried
            for sub, index in zip(sys.subsystems, self._states, strict=True):
                sub.restore_state(index)
            self._release_states(quietly=True)
            raise
        except BaseException:
            self._release_states(quietly=True)
            raise
        self._release_states()
        outcome = "converged" if converged else self._not_converged(n, t + h, k, values)
        self.history.push(sys.outputs[REAL])
        return StepDiagnostics(n, t + h, k, values, converged, outcome,
                               list(self.stepper.seconds))

    def _release_states(self, quietly: bool = False) -> None:
        """Free the states saved at the step start (``quietly``: while an error propagates)."""
        for sub, index in zip(self.system.subsystems, self._states, strict=True):
            try:
                sub.release_state(index)
            except Exception:
                if not quietly:
                    raise
                log.debug("%s: could not release state %s after an error", sub.name, index)

    def _not_converged(self, n: int, t: float, iterations: int, values: list[float]) -> str:
        residual = max(values) if values else float("nan")
        if self.policy == "raise":
            raise ConvergenceError(n, t, iterations, residual)
        if self.policy == "warn":
            log.warning("coupling did not converge at step %d (t = %g s) after %d iterations; "
                        "residual %.3e", n, t, iterations, residual)
            return "warned"
        return "accepted"

    # -------------------------------------------------------------- Jacobian for Newton
    def _subsystem_jacobian(self, i: int) -> np.ndarray:
        sys, stepper = self.system, self.stepper
        sub, block = sys.subsystems[i], sys.blocks[i]
        if sub.capabilities.provides_directional_derivatives and not stepper.interpolating[i]:
            return sub.output_input_jacobian()
        u = sys.inputs[REAL][block.inputs[REAL]]
        y = sys.outputs[REAL][block.outputs[REAL]]
        saved_u, saved_y = u.copy(), y.copy()
        saved_discrete = {k: sys.outputs[k][block.outputs[k]].copy() for k in DISCRETE}
        jac = np.zeros((len(y), len(u)))
        for j in range(len(u)):
            delta = self.fd_step * max(abs(saved_u[j]), self.check.scale[block.inputs[REAL]][j])
            sub.restore_state(self._states[i])
            u[:] = saved_u
            u[j] += delta
            stepper.advance(i, self._t, self._h)
            jac[:, j] = (y - saved_y) / delta
        if len(u):  # the subsystem is left at a perturbed step
            self._stepped[i] = _STALE
        u[:] = saved_u
        y[:] = saved_y
        for k in DISCRETE:
            sys.outputs[k][block.outputs[k]] = saved_discrete[k]
        return jac

    def interface_jacobian(self) -> np.ndarray:
        """``dH/dx`` at the last evaluated iterate, shape (n, n), by the chain rule.

        Subsystem sensitivities come from directional derivatives where provided (and inputs
        are not interpolated), else from finite differences with rollback to the step start.
        """
        sys = self.system
        n = sys.n_coupled
        src, scale = sys.source[REAL], sys.scale
        d_outputs = np.zeros((len(sys.outputs[REAL]), n))
        for i in self.order:
            block = sys.blocks[i]
            sl = block.inputs[REAL]
            rows = np.arange(n)[sl]
            d_inputs = np.zeros((len(rows), n))
            d_inputs[np.arange(len(rows)), rows] = 1.0
            fwd = self.forward[sl]
            if fwd.any():
                d_inputs[fwd] = scale[rows[fwd], None] * d_outputs[src[rows[fwd]]]
            if len(rows):
                d_outputs[block.outputs[REAL]] = self._subsystem_jacobian(i) @ d_inputs
        return scale[:, None] * d_outputs[src]
