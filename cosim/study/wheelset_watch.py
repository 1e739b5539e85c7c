"""A warning when a wheelset leaves the range of the flangeless wheel–rail model.

The vehicle model has no flange (knife-edge rails and pure cones, as in the paper): nothing
bounds a wheelset's lateral position relative to the rails, while a real wheel touches the
rail with its flange after a clearance of about 3–9 mm a side. Under strong ground motion
the model's wheelsets can slide tens of centimetres off the rails while its rigid contact
still "holds" (``docs/study-results.md``). The run file records the positions
(``vehicle_MM/wheelset_dy``) and the metrics report their largest change; this watch also
says it while the run goes, once, when any wheelset first moves more than
:data:`EXCURSION_WARNING_M` from its position at the start of the run.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from cosim.results import vehicle_group
from cosim.results.metrics import LATERAL_CHANGES_M

__all__ = ["EXCURSION_WARNING_M", "WheelsetExcursionWatch"]

log = logging.getLogger(__name__)

EXCURSION_WARNING_M = 0.05
"""Change of a wheelset's lateral position from the start [m] that is warned of: 50 mm, the
larger of the changes whose first passing the metrics report, several times any flange
clearance."""
assert EXCURSION_WARNING_M in LATERAL_CHANGES_M  # the summary reports the same passing


class WheelsetExcursionWatch:
    """Logs one warning per run at the first sample where a wheelset's lateral position
    relative to the rails differs from its first recorded value by more than
    :data:`EXCURSION_WARNING_M` (the change the metrics measure,
    :func:`cosim.results.metrics.wheelset_lateral`). NaN samples (a vehicle FMU without the
    ``wheelset[w].dy`` outputs) never warn."""

    def __init__(self) -> None:
        self._start: np.ndarray | None = None
        self.warned = False
        """Whether the warning has been given (the watch is silent from then on)."""

    def check(self, times_s: np.ndarray, wheelset_dy: Sequence[np.ndarray]) -> None:
        """Look at a block of samples: analysis times τ (m,) [s] and, per vehicle from the
        front, the wheelsets' positions (m, n_wheelsets) [m]."""
        if self.warned or not len(wheelset_dy) or not len(times_s):
            return
        dy = np.stack([np.asarray(v, dtype=float) for v in wheelset_dy], axis=1)
        if self._start is None:
            self._start = dy[0].copy()
        with np.errstate(invalid="ignore"):
            over = np.abs(dy - self._start) > EXCURSION_WARNING_M
        if not over.any():
            return
        instant, vehicle, wheelset = np.argwhere(over)[0]
        moved = dy[instant, vehicle, wheelset] - self._start[vehicle, wheelset]
        self.warned = True
        log.warning(
            "%s: wheelset %d has moved %.1f mm sideways relative to the rails since the start "
            "(τ = %.3f s). The model has no flange and a real wheel meets the rail with it "
            "after 3-9 mm: from about here on the run does not describe a wheel on a rail "
            "(docs/vehicle.md; `cosim summary` gives how far the wheelsets went)",
            vehicle_group(int(vehicle) + 1), int(wheelset) + 1, 1e3 * abs(moved),
            float(times_s[instant]))
