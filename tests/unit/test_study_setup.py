"""Run plans of scenarios: geometry, start positions, time grid and analysis window, checked
against hand calculations from the scenario and vehicle data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from cosim.errors import ConfigurationError
from cosim.paths import REPO_ROOT
from cosim.scenario import load_scenario
from cosim.study.bridge_data import bridge_parameters, start_azimuth_deg
from cosim.study.setup import plan_run

PAPER = REPO_ROOT / "examples" / "paper.toml"


@pytest.fixture(scope="module")
def paper():
    return load_scenario(PAPER)


def test_paper_scenario_gives_the_calibrated_paper_bridge(paper):
    """The scenario's geometry (R 750 m, five spans, chord due North, cant 0.105 rad,
    cracked factor 0.5) rebuilds the calibrated parameter file; only the start azimuth
    differs, by the rounding of the file's 7.9068° (< 1e-6 rad)."""
    ours, ref = bridge_parameters(paper), BridgeParameters.paper()
    assert ours.azimuth0 == pytest.approx(ref.azimuth0, abs=1e-6)
    from dataclasses import replace
    assert replace(ours, azimuth0=ref.azimuth0) == ref


def test_start_azimuth_of_a_left_hand_arc():
    """A left-hand arc turns its heading by L/R: the chord lies L/(2R) left of the start
    tangent, so a chord due North starts at +L/(2R) (207/1500 rad = 7.9068°)."""
    assert start_azimuth_deg(0.0, 207.0, 750.0) == pytest.approx(7.9068, abs=1e-4)
    assert start_azimuth_deg(30.0, 100.0, 1000.0) == pytest.approx(30.0 + math.degrees(0.05))


def test_paper_window_matches_the_paper_timings(paper):
    """First wheel 5 m before the bridge at t = 0: it enters at 5/v = 0.15 s. Track 1 lies
    2.25 m inside the deck axis, so its length on the bridge is 207·(1 − 2.25/750) m. The
    Pioneer vehicle's axles span 20.5 m behind a 2.25 m overhang, so the first vehicle is on
    the bridge for (206.379 + 20.5)/v = 6.806 s (the paper: 0–6.82 s on the deck axis): the
    window of a one-vehicle train. The last wheel of the tenth vehicle (225 + 20.5 m behind
    the first wheel) leaves at 0.15 + (206.379 + 245.5)/v = 13.706 s; at h = 5 ms the run
    ends on the last grid instant before, step 2741 (13.705 s)."""
    plan = plan_run(paper)
    v = 120 / 3.6
    assert plan.entry_time_s == pytest.approx(5.0 / v, rel=1e-12)
    assert plan.bridge_track_length_m == pytest.approx(207.0 * (1 - 2.25 / 750.0), rel=1e-12)
    assert plan.s_front0_m == pytest.approx(-5.0 + 2.25, rel=1e-12)
    assert plan.exit_time_s - plan.entry_time_s == pytest.approx((206.379 + 245.5) / v,
                                                                 rel=1e-12)
    assert plan.exit_time_s == pytest.approx(13.70637, abs=1e-5)
    assert (plan.step_s, plan.n_steps) == (0.005, 2741)
    assert plan.earthquake_time_s == pytest.approx(plan.entry_time_s)
    first = plan_run(paper.with_overrides({"train.vehicles": 1}))
    assert first.exit_time_s - first.entry_time_s == pytest.approx(6.80637, abs=1e-5)
    assert first.exit_time_s - first.entry_time_s == pytest.approx(6.82, abs=0.02)


def test_vehicle_line_is_the_bridge_track_line(paper):
    """Over the bridge, the vehicles' line (with its approach) and the bridge model's own
    track 1 line have the same curvature, cant and length, point by point."""
    plan = plan_run(paper)
    line, start = plan.vehicle_line(), plan.line_bridge_start_m
    bridge_line = BridgeModel(plan.bridge).mesh.tracks[0]
    s = np.linspace(0.0, bridge_line.length, 9)
    np.testing.assert_allclose(line.curvature(start + s), bridge_line.curvature(s), rtol=1e-12)
    np.testing.assert_allclose(line.cant(start + s), bridge_line.cant(s), rtol=1e-12)
    assert bridge_line.length == pytest.approx(plan.bridge_track_length_m, rel=1e-9)
    rear = plan.s_front0_m - plan.train_length_m
    assert start + rear > 0.0, "the whole train starts on the modelled line"


def test_cases_differ_in_vehicles_and_earthquake(paper):
    """(i) has the train and no earthquake, (ii) the bridge alone under the earthquake on
    the same window, (iii) both."""
    i, ii, iii = (plan_run(paper, c) for c in ("train-only", "ec8-mass", "coupled"))
    assert (i.n_vehicles, i.earthquake) == (10, False)
    assert (ii.n_vehicles, ii.earthquake) == (0, True)
    assert (iii.n_vehicles, iii.earthquake) == (10, True)
    assert i.n_steps == ii.n_steps == iii.n_steps


def test_duration_cuts_the_run_and_start_time_counts_from_entry(paper):
    """With duration_s the run ends on the first grid instant ≥ entry + duration: entry at
    0.15 s, 1 s later is 1.15 s, step 115 of 10 ms; the earthquake start counts from the
    first vehicle entering. The analysis window stored is the one run, τ = 0 to 1.0 s."""
    sc = paper.with_overrides({"solver.duration_s": 1.0, "solver.step_s": 0.01,
                               "earthquake.start_s": 3.11})
    plan = plan_run(sc)
    assert plan.n_steps == 115
    assert plan.stop_time_s == pytest.approx(1.15, abs=1e-12)
    assert plan.earthquake_time_s == pytest.approx(0.15 + 3.11, abs=1e-12)
    assert plan.cut_by_duration and plan.window_end_s == pytest.approx(1.0, abs=1e-12)
    # 0.1 s after entry is 0.25 s: not on the 20 ms grid, so the next instant, step 13
    plan = plan_run(paper.with_overrides({"solver.duration_s": 0.1, "solver.step_s": 0.02}))
    assert plan.n_steps == 13 and plan.window_end_s == pytest.approx(0.11, abs=1e-12)


def test_a_cut_just_short_of_the_exit_stops_on_the_whole_passage_last_step(paper):
    """The whole paper passage (5 ms) is 2741 steps, the last instant before the last wheel
    leaves at 13.706 s. A duration ending 1 ms before that exit would round up to step 2742,
    past the exit; the run stops at 2741 like the whole passage."""
    whole = plan_run(paper.with_overrides({"solver.step_s": 0.005}))
    assert whole.n_steps == 2741
    short = whole.exit_time_s - whole.entry_time_s - 0.001
    cut = plan_run(paper.with_overrides({"solver.step_s": 0.005, "solver.duration_s": short}))
    assert cut.n_steps == 2741
    assert cut.stop_time_s < cut.exit_time_s


def test_a_duration_past_the_crossing_is_named_once(paper, caplog):
    """A duration longer than the crossing ends the run with the last wheel on the bridge,
    as without one; the log says so, once for the same plan (a study plans it six times).
    It had ended silently earlier than asked."""
    whole = plan_run(paper.with_overrides({"solver.step_s": 0.005}))
    long = paper.with_overrides({"solver.step_s": 0.005, "solver.duration_s": 31.5})
    with caplog.at_level("WARNING", logger="cosim.study.setup"):
        assert plan_run(long).n_steps == plan_run(long).n_steps == whole.n_steps == 2741
    warned = [r.getMessage() for r in caplog.records if "reaches past" in r.getMessage()]
    tau = 2741 * 0.005 - whole.entry_time_s
    assert warned == [f"solver.duration_s = 31.5 s reaches past the crossing: the run ends "
                      f"when the last wheel leaves the bridge, at τ = {tau:.3f} s"]


def test_window_end_stored_in_the_run_file_is_the_window_run(paper):
    """``window_end_s`` of the run file: 3.0 s for examples/quick.toml (duration_s = 3, its
    last sample at τ = 3.0 s), not the 7.556 s the two vehicles would take to leave; the
    whole passage for the paper case (the last wheel leaving at τ = 13.556 s)."""
    from cosim.study.run import _metadata

    quick = plan_run(load_scenario(REPO_ROOT / "examples" / "quick.toml"))
    extra = _metadata(quick, None, "cosim", {}).extra
    assert extra["window_start_s"] == 0.0
    assert extra["window_end_s"] == pytest.approx(3.0, abs=1e-12)
    assert extra["window_end_s"] == pytest.approx(quick.stop_time_s - quick.entry_time_s)
    full = plan_run(paper)
    assert not full.cut_by_duration
    assert _metadata(full, None, "cosim", {}).extra["window_end_s"] == pytest.approx(13.55637,
                                                                                abs=1e-5)


def test_unknown_case_and_span_count_are_refused(paper):
    with pytest.raises(ConfigurationError, match="case 'wind'"):
        plan_run(paper, "wind")
    sc = paper.with_overrides({"bridge.spans_m": [50.0, 50.0], "bridge.length_m": 100.0})
    with pytest.raises(ConfigurationError, match="5 spans"):
        plan_run(sc)


def test_vehicle_line_heads_like_the_deck_at_the_bridge_start():
    """The vehicles' line and the bridge deck share the heading at the bridge start (and so
    map the E/N ground components onto the same local directions)."""
    import math

    from bridge_fmu.model import BridgeModel
    from cosim.paths import REPO_ROOT
    from cosim.scenario import load_scenario
    from cosim.study.setup import plan_run

    plan = plan_run(load_scenario(REPO_ROOT / "examples" / "paper.toml"))
    line = plan.vehicle_line()
    deck_track = BridgeModel(plan.bridge).mesh.tracks[plan.track_index - 1]
    at_start = float(line.azimuth(plan.line_bridge_start_m))
    assert at_start == pytest.approx(float(deck_track.azimuth(0.0)), abs=1e-9)
    assert at_start == pytest.approx(plan.bridge.azimuth0, abs=1e-9)
    assert abs(plan.bridge.azimuth0) > math.radians(1.0)


def test_vehicles_closer_than_their_length_are_refused(paper):
    """Fronts 1 m apart put 25 m vehicles into each other: refused, naming train.spacing_m
    and the vehicle length (it had run, with results); one vehicle needs no spacing."""
    length = plan_run(paper).vehicle.vehicle_length
    with pytest.raises(ConfigurationError, match=r"train\.spacing_m: 1 m .* less than a "
                                                 rf"vehicle's length, {length:g} m"):
        plan_run(paper.with_overrides({"train.vehicles": 2, "train.spacing_m": 1.0}))
    assert plan_run(paper.with_overrides({"train.vehicles": 2,
                                          "train.spacing_m": length})).n_vehicles == 2
    assert plan_run(paper.with_overrides({"train.vehicles": 1,
                                          "train.spacing_m": 1.0})).n_vehicles == 1


def test_an_earthquake_outside_the_run_is_reported(paper, caplog):
    """In a run of 2 s after the entry, a start 311 s after it (a typo for 3.11) leaves a
    coupled run without ground motion: the run's motion says so, at warning level; a start
    inside the run does not. Record files given with the synthetic record are named as not
    used (they had been ignored without a word)."""
    import logging

    from cosim.study.ground import run_ground_motion

    window = {"solver.duration_s": 2.0}
    with caplog.at_level(logging.WARNING, logger="cosim.study.ground"):
        run_ground_motion(plan_run(paper.with_overrides({**window,
                                                         "earthquake.start_s": 1.0})))
        assert not caplog.records
        run_ground_motion(plan_run(paper.with_overrides({**window,
                                                         "earthquake.start_s": 311.0})))
    assert len(caplog.records) == 1
    assert "lies outside the run" in caplog.text and "start_s = 311 s" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="cosim.study.ground"):
        run_ground_motion(plan_run(paper.with_overrides({**window,
                                                         "earthquake.files": ["a.AT2"]})))
    assert caplog.messages == ["paper: earthquake.files (a.AT2) are not used: "
                               "earthquake.record is 'synthetic' (set it to 'files' to run "
                               "them)"]


def test_a_vehicle_file_is_found_beside_the_scenario(tmp_path, monkeypatch):
    """``train.vehicle = "mine.toml"`` is looked for as given, then beside the scenario
    file, like record files (it had been read from the working folder only); not found, the
    error names both places."""
    import shutil

    from cosim.study.run import anchored_vehicle_file

    folder = tmp_path / "case"
    folder.mkdir()
    shutil.copy(REPO_ROOT / "vehicle_fmu" / "data" / "pioneer.toml", folder / "mine.toml")
    monkeypatch.chdir(tmp_path)
    sc = load_scenario(PAPER).with_overrides({"train.vehicle": "mine.toml"})
    found = anchored_vehicle_file(sc, folder)
    assert found.train.vehicle == str((folder / "mine.toml").resolve())
    assert plan_run(found).vehicle == plan_run(load_scenario(PAPER)).vehicle
    with pytest.raises(ConfigurationError, match=r"mine\.toml not found \(looked for "
                                                 r"mine\.toml and .*other.mine\.toml\)"):
        anchored_vehicle_file(sc, tmp_path / "other")
    assert anchored_vehicle_file(load_scenario(PAPER), folder).train.vehicle == "pioneer"
