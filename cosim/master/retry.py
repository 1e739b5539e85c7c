"""Retrying a macro step that a subsystem rejected (fmi2Discard) with smaller steps.

When a subsystem rejects the step from ``t`` over ``H`` (:class:`StepRejectedError`, which
``fmi2Discard`` raises), :class:`DiscardRetry` returns every subsystem to its state at ``t``
and takes the step as two halves, each of which may be halved again, down to
``min_step_size``. The macro-step grid is kept: the pieces end exactly at ``t + H`` and only
the outputs at ``t + H`` are recorded; the step's diagnostics list every rejected attempt
(start time, step size, instance) and the number of accepted pieces.

Returning to ``t``:

- implicit schemes saved every state at the step start already and restore it themselves
  when a subsystem rejects the step (no extra cost);
- explicit schemes are retried only when every subsystem can get and set its state: the
  retry then saves every state at the start of each macro step (and tells the FMUs that
  earlier states may be restored). Otherwise a rejected step stops the run with
  :class:`DiscardNotRetriedError` saying why.

Inside a retried step the scheme holds the coupled outputs (extrapolation order 0) over each
piece; its extrapolation history on the macro grid is kept and continues with the outputs
at ``t + H``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from cosim.errors import ConfigurationError, SubsystemError
from cosim.master.coupling import CoupledSystem
from cosim.master.extrapolation import OutputHistory
from cosim.master.rejection import StepRejectedError
from cosim.master.schemes import Scheme, StepDiagnostics
from cosim.master.variables import TYPES, VariableType

log = logging.getLogger(__name__)
_OUTCOME_RANK = {"explicit": 0, "converged": 0, "accepted": 1, "warned": 2}


class DiscardNotRetriedError(StepRejectedError):
    """A rejected step that cannot be retried; the message says why (``reason``)."""

    def __init__(self, cause: StepRejectedError, reason: str) -> None:
        self.reason = reason
        self.cause = cause
        super().__init__(cause.instance, cause.call, cause.time)
        self.args = (f"{cause}; not retried: {reason}",)

    def __str__(self) -> str:
        return self.args[0]


@dataclass(frozen=True)
class DiscardRetry:
    """What to do when a subsystem rejects a macro step: halve it, down to a minimum.

    Parameters
    ----------
    min_step_size
        Smallest step size [s] a retried piece may have; a piece that would be smaller is not
        tried and the run stops with :class:`DiscardNotRetriedError`.
    """

    min_step_size: float

    def __post_init__(self) -> None:
        if not self.min_step_size > 0:
            raise ConfigurationError(
                [f"min_step_size {self.min_step_size} must be positive"], "discard retry")

    def bind(self, system: CoupledSystem, scheme: Scheme) -> RetryingStepper:
        """Return the stepper that takes the macro steps of ``scheme`` with retries.

        Call after ``scheme.initialize(system)``.
        """
        return RetryingStepper(self, system, scheme)


class RetryingStepper:
    """Takes macro steps with a bound scheme, retrying rejected ones (see module docstring)."""

    def __init__(self, policy: DiscardRetry, system: CoupledSystem, scheme: Scheme) -> None:
        self.policy = policy
        self.system = system
        self.scheme = scheme
        cannot = [s.name for s in system.subsystems if not s.capabilities.can_get_and_set_state]
        self.own_rollback = not scheme.implicit and not cannot
        self.refusal = "" if scheme.implicit or not cannot else (
            f"the explicit scheme cannot return {', '.join(map(repr, cannot))} to the step "
            "start (canGetAndSetFMUstate is false)")
        if self.own_rollback:
            for sub in system.subsystems:
                sub.expect_rollback(True)

    def step(self, n: int, t: float, h: float) -> StepDiagnostics:
        """Advance every subsystem from ``t`` to ``t + h`` [s] (macro step ``n``)."""
        retries: list[tuple[float, float, str]] = []
        pieces = self._attempt(n, t, h, retries)
        if not retries:
            return pieces[0]
        return _combined(n, t + h, pieces, retries)

    # ---------------------------------------------------------------- internals
    def _attempt(self, n: int, t: float, h: float, retries: list) -> list[StepDiagnostics]:
        sys = self.system
        saved_buffers = {k: sys.outputs[k].copy() for k in TYPES}
        states = [s.save_state() for s in sys.subsystems] if self.own_rollback else None
        try:
            diagnostics = self.scheme.step(n, t, h)
        except StepRejectedError as exc:
            rejected = exc
        except BaseException:
            if states is not None:
                self._release(states)
            raise
        else:
            if states is not None:
                self._release(states)
            return [diagnostics]
        half = 0.5 * h
        if self.refusal:
            raise DiscardNotRetriedError(rejected, self.refusal) from rejected
        if half < self.policy.min_step_size * (1.0 - 1e-12):
            if states is not None:
                self._release(states)
            raise DiscardNotRetriedError(
                rejected, f"half the step, {half:.6g} s, is below the minimum step size "
                          f"{self.policy.min_step_size:.6g} s") from rejected
        if states is not None:
            for sub, index in zip(sys.subsystems, states, strict=True):
                sub.restore_state(index)
            self._release(states)
        for k in TYPES:
            sys.outputs[k][:] = saved_buffers[k]
        retries.append((t, h, rejected.instance))
        log.info("%s rejected the step from t = %g s over %g s (macro step %d); retrying with "
                 "%g s", rejected.instance, t, h, n, half)
        return self._halves(n, t, half, retries)

    def _halves(self, n: int, t: float, half: float, retries: list) -> list[StepDiagnostics]:
        scheme = self.scheme
        history = scheme.history
        held = OutputHistory(0)
        held.push(self.system.outputs[VariableType.REAL])
        scheme.history = held
        try:
            pieces = self._attempt(n, t, half, retries)
            pieces += self._attempt(n, t + half, half, retries)
        finally:
            scheme.history = history
        history.push(self.system.outputs[VariableType.REAL])
        return pieces

    def _release(self, states: list[int]) -> None:
        for sub, index in zip(self.system.subsystems, states, strict=True):
            try:
                sub.release_state(index)
            except SubsystemError:
                log.warning("%s: could not release the state saved for a retry", sub.name)


def _combined(n: int, time: float, pieces: list[StepDiagnostics],
              retries: list[tuple[float, float, str]]) -> StepDiagnostics:
    """One diagnostics record for macro step ``n`` taken in ``pieces``."""
    residuals = [max(values) for values in zip(*(p.residuals for p in pieces), strict=True)]
    seconds = [sum(values) for values in zip(*(p.seconds for p in pieces), strict=True)]
    outcome = max((p.outcome for p in pieces), key=lambda o: _OUTCOME_RANK.get(o, 0))
    return StepDiagnostics(n, time, sum(p.iterations for p in pieces), residuals,
                           all(p.converged for p in pieces), outcome, seconds, list(retries),
                           len(pieces))
