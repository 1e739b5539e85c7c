"""`cosim compare` arithmetic: differences, relative to the reference peak, and their times."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.results import RunFile, RunMetadata, RunWriter, layout
from cosim.results.compare import compare_runs, format_comparison, same_grid


def _run(path, time, uz, ur, ground=True):
    meta = RunMetadata(
        scenario_toml="", record_label="none", solver="cosim", step_s=float(time[1] - time[0])
    )
    specs = layout.bridge_signals() + (layout.ground_signals()[:1] if ground else [])
    with RunWriter(path, meta) as writer:
        writer.define_all(specs)
        values = {"bridge/midpoint_uz": uz, "bridge/midpoint_ur": ur}
        if ground:
            values["ground/a_east"] = np.zeros(time.size)
        writer.append_block(time, values)
    return path


def test_same_grid_difference_relative_to_reference_peak(tmp_path):
    """B = A + 2e-4·δ(t = 0.25 s) on uz: max diff 2e-4, relative 2e-4/3e-3, at 0.25 s."""
    t = np.arange(501) * 0.001
    uz = -3e-3 * np.sin(np.pi * t)  # peak |uz| = 3e-3 at t = 0.5 s
    ur = 1e-3 * np.cos(2 * np.pi * t)
    bump = np.where(np.isclose(t, 0.25), 2e-4, 0.0)
    a = _run(tmp_path / "a.h5", t, uz, ur)
    b = _run(tmp_path / "b.h5", t, uz + bump, ur, ground=False)
    with RunFile(a) as ra, RunFile(b) as rb:
        result = compare_runs(ra, rb)
    assert result["interpolated"] is False
    entry = result["signals"]["bridge/midpoint_uz"]
    assert entry["max_abs_diff"] == pytest.approx(2e-4, rel=1e-12)
    assert entry["relative_to_peak"] == pytest.approx(2e-4 / 3e-3, rel=1e-9)
    assert entry["time_s"] == pytest.approx(0.25)
    assert result["signals"]["bridge/midpoint_ur"]["max_abs_diff"] == 0.0
    assert result["only_in_reference"] == ["ground/a_east"]
    assert "same time grid" in format_comparison(result)


def test_a_run_that_turns_nan_is_not_reported_as_equal(tmp_path):
    """B equals A until it turns NaN at 0.3 s: the difference is unbounded from there (it
    had been 0, NaN samples left out), at the first such sample, with their count; NaN in
    both runs at the same samples is still left out."""
    t = np.arange(501) * 0.001
    uz = -3e-3 * np.sin(np.pi * t)
    ur = np.where(t >= 0.4, np.nan, 1e-3 * np.cos(2 * np.pi * t))
    broken = np.where(t >= 0.3, np.nan, uz)
    a = _run(tmp_path / "a.h5", t, uz, ur)
    b = _run(tmp_path / "b.h5", t, broken, ur)
    with RunFile(a) as ra, RunFile(b) as rb:
        result = compare_runs(ra, rb)
    entry = result["signals"]["bridge/midpoint_uz"]
    assert entry["max_abs_diff"] == entry["relative_to_peak"] == float("inf")
    assert entry["time_s"] == pytest.approx(0.3) and entry["one_sided"] == 201
    both = result["signals"]["bridge/midpoint_ur"]
    assert both["max_abs_diff"] == 0.0 and both["one_sided"] == 0
    assert "201 samples finite in one run only" in format_comparison(result)


def test_different_grids_are_interpolated_onto_the_reference(tmp_path):
    """B sampled twice as finely over a shorter interval; linear signals interpolate exactly,
    so the difference is the constant offset 1e-4 (rounding only) over the shared interval."""
    ta = np.arange(101) * 0.01  # 0 .. 1 s
    tb = np.arange(161) * 0.005  # 0 .. 0.8 s
    a = _run(tmp_path / "a.h5", ta, 2e-3 * ta, -ta)
    b = _run(tmp_path / "b.h5", tb, 2e-3 * tb + 1e-4, -tb)
    with RunFile(a) as ra, RunFile(b) as rb:
        result = compare_runs(ra, rb)
    assert result["interpolated"] is True
    assert result["grid"]["samples"] == 81 and result["grid"]["end_s"] == pytest.approx(0.8)
    uz = result["signals"]["bridge/midpoint_uz"]
    assert uz["max_abs_diff"] == pytest.approx(1e-4, rel=1e-9)
    assert uz["reference_peak"] == pytest.approx(2e-3 * 0.8)
    assert result["signals"]["bridge/midpoint_ur"]["max_abs_diff"] < 1e-12
    assert "interpolated linearly" in format_comparison(result)


def test_grid_identity_tolerates_rounding_only():
    t = np.arange(10) * 0.002
    assert same_grid(t, t + 1e-15)
    assert not same_grid(t, t + 1e-6)
    assert not same_grid(t, t[:-1])


def test_a_signal_without_finite_values_is_reported_not_compared(tmp_path):
    """A history that is NaN throughout in one run (the car-body accelerations of a vehicle
    FMU without floor outputs) is listed without numbers instead of failing the comparison;
    one NaN in part of one run only is a difference without bound from its first such
    sample (it had been compared where both were finite, which hid a run turning NaN)."""
    t = np.linspace(0.0, 1.0, 11)
    nan = np.full(t.size, np.nan)
    partly = np.where(t < 0.5, np.nan, 2e-3)
    a = _run(tmp_path / "a.h5", t, np.zeros(t.size), partly)
    b = _run(tmp_path / "b.h5", t, nan, np.full(t.size, 1e-3))
    with RunFile(a) as ra, RunFile(b) as rb:
        result = compare_runs(ra, rb)
    assert result["signals"]["bridge/midpoint_uz"]["max_abs_diff"] is None
    radial = result["signals"]["bridge/midpoint_ur"]
    assert radial["max_abs_diff"] == float("inf") and radial["time_s"] == 0.0
    assert radial["one_sided"] == 5
    assert "no finite values to compare" in format_comparison(result)


def test_a_run_that_stopped_early_is_compared_as_far_as_it_went(tmp_path):
    """B is A's first 300 samples, left ``running`` (a killed run): the grids are the same
    over those samples, nothing is interpolated, the difference there is zero, and the text
    says that B did not complete and where it ends (it used to report different grids,
    interpolated, and no status, which read as perfect agreement)."""
    t = np.arange(501) * 0.001
    uz, ur = -3e-3 * np.sin(np.pi * t), 1e-3 * np.cos(2 * np.pi * t)
    a = _run(tmp_path / "a.h5", t, uz, ur)
    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=0.001)
    writer = RunWriter(tmp_path / "b.h5", meta, flush_interval_s=1e-9)
    writer.define_all(layout.bridge_signals())
    writer.append_block(t[:300], {"bridge/midpoint_uz": uz[:300], "bridge/midpoint_ur": ur[:300]})
    writer.flush()  # left open: the file says running, as after a SIGKILL
    with RunFile(a) as ra, RunFile(tmp_path / "b.h5") as rb:
        result = compare_runs(ra, rb)
    writer.close("failed")
    assert result["interpolated"] is False
    assert result["status"] == {"reference": "completed", "other": "running"}
    assert result["grid"]["samples"] == 300 and result["grid"]["end_s"] == pytest.approx(0.299)
    assert result["signals"]["bridge/midpoint_uz"]["max_abs_diff"] == 0.0
    text = format_comparison(result)
    assert "warning: the other run is 'running', not completed" in text
    assert "the other run ends at 0.299 s: the 300 samples both hold are compared" in text
