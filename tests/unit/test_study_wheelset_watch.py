"""The run's warning when a wheelset leaves the flangeless model's range
(:class:`cosim.study.wheelset_watch.WheelsetExcursionWatch`, called by ``RunSink``).

A warning comes once per run, at the first sample where any wheelset has moved more than
50 mm from its first recorded position (the change the metrics measure), naming the vehicle,
the wheelset, the change and the analysis time; samples below the limit, NaN samples (a
vehicle FMU without the outputs) and later passings stay silent.
"""

from __future__ import annotations

import logging

import numpy as np

from cosim.study.wheelset_watch import EXCURSION_WARNING_M, WheelsetExcursionWatch

LOGGER = "cosim.study.wheelset_watch"


def _blocks(n_vehicles=3, m=80):
    """Two blocks of m samples 10 ms apart: every wheelset 30 mm off the rail centre at the
    start (the curving offset); from sample 60 on, in the first block, vehicle 2's wheelset 3
    moves out by 1 mm a sample, so that its change from the start first exceeds 50 mm (51 mm)
    at sample 110, in the second block (whose first sample is 21 mm off the start: a watch
    taking each block's first sample as the start would warn later)."""
    t = np.arange(2 * m) * 0.01
    dy = np.full((2 * m, n_vehicles, 4), 0.03)
    dy[60:, 1, 2] += 1e-3 * np.arange(1, 2 * m - 60 + 1)
    return t, dy


def test_one_warning_at_the_first_passing(caplog):
    t, dy = _blocks()
    watch = WheelsetExcursionWatch()
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        for block in (slice(0, 80), slice(80, 160)):
            watch.check(t[block], [dy[block, v] for v in range(3)])
    (record,) = caplog.records
    assert record.getMessage().startswith(
        "vehicle_02: wheelset 3 has moved 51.0 mm sideways relative to the rails since the "
        "start (τ = 1.100 s)")
    assert watch.warned
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        watch.check(t[80:], [dy[80:, v] + 1.0 for v in range(3)])  # further off: no repeat
    assert caplog.records == []


def test_no_warning_below_the_limit_or_without_positions(caplog):
    t = np.arange(100) * 0.01
    near = np.full((100, 4), -0.03)
    near[60, 1] += EXCURSION_WARNING_M * 0.99  # 49.5 mm: not more than 50
    nan = np.full((100, 4), np.nan)  # a vehicle FMU without wheelset[w].dy
    watch = WheelsetExcursionWatch()
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        watch.check(t, [near, nan])
        watch.check(t[:0], [near[:0], nan[:0]])  # an empty block
        watch.check(t, [])  # the bridge alone
    assert caplog.records == [] and not watch.warned


def test_the_run_sink_watches_every_block(tmp_path, caplog):
    """Both solvers hand their samples to ``RunSink.append_block``, which checks them."""
    from cosim.results import RunMetadata, RunWriter
    from cosim.study.signals import RunSink, VehicleSample

    t, dy = _blocks(n_vehicles=2)
    n = len(t)
    meta = RunMetadata(scenario_toml="", record_label="none", solver="monolithic", step_s=0.01)
    with RunWriter(tmp_path / "run.h5", meta) as writer:
        sink = RunSink(writer, 2, coupling=False)
        vehicles = VehicleSample.of_block(np.zeros((n, 2, 2, 3)), np.zeros((n, 2, 8, 3)),
                                          np.ones((n, 2, 8), bool), np.ones((n, 2, 8), bool),
                                          dy)
        with caplog.at_level(logging.WARNING, logger=LOGGER):
            sink.append_block(t, np.zeros((n, 2)), np.zeros((n, 3)), vehicles, np.ones(n),
                              np.zeros(n))
    assert [r.getMessage()[:30] for r in caplog.records] == ["vehicle_02: wheelset 3 has mov"]
