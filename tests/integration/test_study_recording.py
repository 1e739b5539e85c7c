"""The co-simulation's run file holds each instant's values at that instant, however the
recorder batches them (``cosim.study.cosim_backend.CosimRecorder`` gathers instants into
blocks of ``BLOCK_ROWS`` and hands them over when the block is full or the run file is
about to write).

The check is independent of the solver: the recorded ground acceleration must be the
scenario's ground motion evaluated at each sample's time (to 1e-12 of its peak: the sample
time read back, τ + t_in, differs from the master's grid time in the last bit, and the
record is interpolated between its points; a sample from another instant is wrong by the
motion's own variation, of order its peak). The run has more than two blocks of
samples and a flush interval longer than the run, so blocks are handed over full, several
times, before the file is written.
"""

from __future__ import annotations

import numpy as np

from cosim.paths import REPO_ROOT
from cosim.results import RunFile
from cosim.scenario.config import load_scenario
from cosim.study.cosim_backend import CosimRecorder
from cosim.study.ground import GROUND_OUTPUTS, run_ground_motion
from cosim.study.run import run_scenario
from cosim.study.setup import plan_run

QUICK = REPO_ROOT / "examples" / "quick.toml"


def test_every_sample_holds_the_values_of_its_instant(tmp_path) -> None:
    scenario = load_scenario(QUICK).with_overrides({
        "train.vehicles": 1, "solver.step_s": 0.002, "solver.duration_s": 1.2,
        "output.flush_s": 600.0})
    path = run_scenario(scenario, tmp_path / "run.h5", base_dir=QUICK.parent)
    plan = plan_run(scenario)
    motion = run_ground_motion(plan, QUICK.parent)
    with RunFile(path) as run:
        assert run.samples > 2 * CosimRecorder.BLOCK_ROWS
        run_clock = run.time - run.attrs["run_start_s"]
        recorded = np.column_stack([run.signal(f"ground/{q}") for q in GROUND_OUTPUTS])
        load = run.signal("vehicle_01/P")
    expected = np.array([motion.acceleration(t) for t in run_clock])
    assert np.abs(expected).max() > 0.0
    np.testing.assert_allclose(recorded, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    # and the wheel loads do not repeat a block: consecutive blocks differ
    rows = CosimRecorder.BLOCK_ROWS
    assert not np.array_equal(load[rows:2 * rows], load[:rows])
