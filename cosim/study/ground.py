"""The ground motion of a run and its in-process source for the co-simulation.

The motion comes from the scenario's ``[earthquake]`` table through
:func:`cosim.ground_motion.load_ground_motion`, started at the run-clock time
``plan.earthquake_time_s`` (the scenario's start time counts from the first vehicle
entering the bridge). A case without earthquake has a zero motion.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from cosim.ground_motion import GroundMotion, load_ground_motion
from cosim.master.variables import Variable, VariableType
from cosim.study.setup import RunPlan

log = logging.getLogger(__name__)

GROUND_OUTPUTS = ("a_east", "a_north", "a_up")
"""Outputs of the ground source, also the names of the FMUs' ``ground.*`` inputs."""


def run_ground_motion(plan: RunPlan, base_dir: str | Path | None = None) -> GroundMotion | None:
    """The ground motion of ``plan`` on the run clock, or ``None`` for a case without one.

    Parameters
    ----------
    plan
        The run plan.
    base_dir
        Folder that relative record file names are resolved against (the scenario's).
    """
    if not plan.earthquake:
        return None
    eq = plan.scenario.earthquake
    if eq.record == "synthetic" and eq.files:
        log.warning("%s: earthquake.files (%s) are not used: earthquake.record is 'synthetic' "
                    "(set it to 'files' to run them)", plan.scenario.scenario.name,
                    ", ".join(eq.files))
    motion = load_ground_motion(eq.record, eq.files, seed=eq.seed, scale=eq.scale,
                                component_scale=eq.component_scale,
                                start_time_s=plan.earthquake_time_s, base_dir=base_dir)
    start, end = motion.start_time_s, motion.start_time_s + motion.duration_s
    if end <= 0.0 or start >= plan.stop_time_s:
        log.warning("%s: the earthquake (%.6g to %.6g s on the analysis clock, "
                    "earthquake.start_s = %.6g s) lies outside the run (%.6g to %.6g s): the "
                    "%s run has no ground motion", plan.scenario.scenario.name,
                    start - plan.entry_time_s, end - plan.entry_time_s, eq.start_s,
                    -plan.entry_time_s, plan.stop_time_s - plan.entry_time_s, plan.case)
    return motion


def ground_acceleration(motion: GroundMotion | None, time_s: float) -> np.ndarray:
    """Free-field ground acceleration (east, north, up) [m/s²] at run time ``time_s``."""
    if motion is None:
        return np.zeros(3)
    return np.asarray(motion.acceleration(time_s), dtype=float)


class GroundSource:
    """Process model (see :class:`cosim.master.inprocess.InProcessSubsystem`) whose outputs
    ``a_east``, ``a_north``, ``a_up`` [m/s²] are the ground acceleration at the end of each
    step (at the start time after initialisation), with no inputs."""

    def __init__(self, motion: GroundMotion | None) -> None:
        self.motion = motion
        self.variables = [Variable(name, k, VariableType.REAL, "output", unit="m/s2")
                          for k, name in enumerate(GROUND_OUTPUTS)]
        self._time = 0.0
        self._last: tuple[float, dict[str, float]] | None = None

    def setup(self, start_time: float, start_values: dict) -> None:
        """Set the clock to ``start_time`` [s] (no parameters)."""
        self._time = float(start_time)

    def do_step(self, t: float, h: float, inputs: dict, slopes: dict | None) -> None:
        """Advance the clock to ``t + h`` [s]."""
        self._time = t + h

    def outputs(self) -> dict[str, float]:
        """Ground acceleration at the current time (evaluated once per instant: the
        iterations of a coupled step ask again for the same time)."""
        if self._last is None or self._last[0] != self._time:
            acc = ground_acceleration(self.motion, self._time)
            self._last = (self._time, dict(zip(GROUND_OUTPUTS, acc.tolist(), strict=True)))
        return dict(self._last[1])

    def get_state(self) -> float:
        """The clock [s] (the whole state)."""
        return self._time

    def set_state(self, state: float) -> None:
        """Restore the clock."""
        self._time = float(state)
