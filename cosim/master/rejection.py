"""The error a subsystem raises when it refuses a step but stays usable (fmi2Discard).

A rejected step leaves the subsystem where it can be restored to a saved state and stepped
again with a smaller step size; :mod:`cosim.master.retry` does that. Errors of this kind are
distinct from failures (fmi2Error, fmi2Fatal, exceptions), after which the run stops.
"""

from __future__ import annotations

from cosim.errors import SubsystemError


class StepRejectedError(SubsystemError):
    """A subsystem refused the step from ``time``; a smaller step may succeed."""
