"""The run file holds each instant's values at that instant, however the recorder batches
them (the co-simulation's ``cosim.study.cosim_backend.CosimRecorder`` and the monolithic
run's ``cosim.study.monolithic_backend._BlockRecorder`` gather instants into blocks of
``BLOCK_ROWS`` and hand them over when the block is full or the run file is about to
write).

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
import pytest

from cosim.paths import REPO_ROOT
from cosim.results import RunFile
from cosim.scenario.config import load_scenario
from cosim.study.cosim_backend import CosimRecorder
from cosim.study.ground import GROUND_OUTPUTS, run_ground_motion
from cosim.study.monolithic_backend import _BlockRecorder
from cosim.study.run import run_scenario
from cosim.study.setup import plan_run

QUICK = REPO_ROOT / "examples" / "quick.toml"


@pytest.mark.parametrize(("solver", "recorder"), [("cosim", CosimRecorder),
                                                  ("monolithic", _BlockRecorder)])
def test_every_sample_holds_the_values_of_its_instant(tmp_path, solver, recorder) -> None:
    scenario = load_scenario(QUICK).with_overrides({
        "train.vehicles": 1, "solver.step_s": 0.002, "solver.duration_s": 1.2,
        "output.flush_s": 600.0, "solver.kind": solver})
    path = run_scenario(scenario, tmp_path / "run.h5", base_dir=QUICK.parent)
    plan = plan_run(scenario)
    motion = run_ground_motion(plan, QUICK.parent)
    with RunFile(path) as run:
        assert run.attrs["solver"] == solver
        assert run.samples > 2 * recorder.BLOCK_ROWS
        run_clock = run.time - run.attrs["run_start_s"]
        recorded = np.column_stack([run.signal(f"ground/{q}") for q in GROUND_OUTPUTS])
        vehicle = {q: run.signal(f"vehicle_01/{q}") for q in ("P", "Q", "carbody_az",
                                                               "carbody_ay")}
    expected = np.array([motion.acceleration(t) for t in run_clock])
    assert np.abs(expected).max() > 0.0
    np.testing.assert_allclose(recorded, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    # and the vehicle's signals do not repeat a block (a reused buffer handed over without
    # copying): consecutive blocks differ
    rows = recorder.BLOCK_ROWS
    for name, values in vehicle.items():
        assert not np.array_equal(values[rows:2 * rows], values[:rows]), name


def test_the_monolithic_run_records_the_train_as_each_vehicle(tmp_path, monkeypatch) -> None:
    """The monolithic run records its batched vehicles from their stacked outputs
    (``MonolithicOutputs.train``); the run file is that of the per-vehicle samples, bit for
    bit, in every signal (three vehicles, some wheels on the bridge and some off)."""
    from cosim.monolithic.system import MonolithicSystem

    scenario = load_scenario(QUICK).with_overrides({
        "train.vehicles": 3, "solver.duration_s": 0.6, "solver.kind": "monolithic"})
    calls = []
    add_train = _BlockRecorder.add_train
    monkeypatch.setattr(_BlockRecorder, "add_train",
                        lambda self, *args: calls.append(1) or add_train(self, *args))
    stacked = run_scenario(scenario, tmp_path / "stacked.h5", base_dir=QUICK.parent)
    stacked_calls = len(calls)
    monkeypatch.setattr(MonolithicSystem, "_train_outputs", lambda self, found, wheels: None)
    calls.clear()
    each = run_scenario(scenario, tmp_path / "each.h5", base_dir=QUICK.parent)
    assert not calls
    with RunFile(stacked) as a, RunFile(each) as b:
        assert stacked_calls == a.samples - 1 > 50  # every instant after t = 0 stacked
        names = b.signal_keys()
        assert a.signal_keys() == names
        assert {f"vehicle_0{m}/{q}" for m in (1, 2, 3)
                for q in ("wheelset_dy", "on_bridge", "carbody_az", "P")} <= set(names)
        for name in names:
            np.testing.assert_array_equal(a.signal(name), b.signal(name), err_msg=name)
        on = np.concatenate([a.signal(f"vehicle_0{m}/on_bridge") for m in (1, 2, 3)])
        assert on.any() and not on.all()
