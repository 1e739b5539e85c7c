"""Small parts of the study runner: the ground source, the bridge file, the CLI overrides."""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.parameters import BridgeParameters
from cosim.cli import build_parser
from cosim.cli.commands.run import apply_overrides, parse_override
from cosim.errors import ConfigurationError
from cosim.ground_motion import default_motion
from cosim.paths import REPO_ROOT
from cosim.scenario import load_scenario
from cosim.study.bridge_data import bridge_data, write_bridge_file
from cosim.study.cosim_backend import (
    FORCE_SCALE_N,
    RAIL_SCALES,
    RAIL_YAW_SCALE,
    RELATIVE_FLOOR,
    connections,
    measures,
    scheme,
    slot,
)
from cosim.study.ground import GroundSource
from cosim.study.setup import plan_run


def test_ground_source_gives_the_motion_at_the_end_of_each_step():
    """After setup at t0 the outputs are the motion at t0; after do_step(t, h) at t + h;
    a restored state gives the earlier values again."""
    motion = default_motion().starting_at(0.5)
    src = GroundSource(motion)
    src.setup(0.0, {})
    assert list(src.outputs().values()) == [0.0, 0.0, 0.0]
    saved = src.get_state()
    src.do_step(1.0, 0.25, {}, None)
    np.testing.assert_array_equal(list(src.outputs().values()), motion.acceleration(1.25))
    src.set_state(saved)
    assert list(src.outputs().values()) == [0.0, 0.0, 0.0]


def test_bridge_file_reads_back_to_the_same_parameters(tmp_path):
    """The parameter file handed to the bridge FMU reads back to exactly the parameters the
    monolithic solver builds from the same data."""
    sc = load_scenario(REPO_ROOT / "examples" / "paper.toml").with_overrides(
        {"bridge.radius_m": 1200.0, "bridge.cracked_factor": 0.7})
    data = bridge_data(sc)
    path = write_bridge_file(data, tmp_path / "b.toml")
    assert BridgeParameters.from_toml(path) == BridgeParameters.from_dict(data)
    assert BridgeParameters.from_toml(path).radius == 1200.0


def test_connections_follow_the_interface_slot_rule():
    """Wheel k of vehicle m feeds slot 8(m−1)+k (docs/interface.md §4): 15 connections per
    wheel (8 forward, on_bridge→active counted in them, and 8 rail motions back, v_x and the
    yaw with them) and the 3 ground components to each FMU."""
    conns = connections(2)
    assert slot(2, 3) == 11
    assert len(conns) == 2 * 8 * 16 + 3 * 3
    pairs = {(c.source_component, c.source_variable, c.target_component, c.target_variable)
             for c in conns}
    assert ("vehicle_02", "wheel[3].Fz", "bridge", "contact[11].Fz") in pairs
    assert ("bridge", "contact[11].uz", "vehicle_02", "wheel[3].uz") in pairs
    assert ("bridge", "contact[11].vx", "vehicle_02", "wheel[3].vx") in pairs
    assert ("bridge", "contact[11].yaw", "vehicle_02", "wheel[3].yaw") in pairs
    assert ("vehicle_01", "wheel[8].on_bridge", "bridge", "contact[8].active") in pairs


def test_solver_extrapolation_reaches_the_coupling_scheme():
    """``solver.extrapolation`` is the order of the scheme's predictor (implicit) or of its
    held inputs (explicit); the paper case uses 1, the default is 0, and an order the
    master does not have is a configuration error naming the key."""
    paper = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    assert scheme(plan_run(paper)).extrapolation == 1
    explicit = paper.with_overrides({"solver.implicit": False, "solver.extrapolation": 2})
    assert scheme(plan_run(explicit)).extrapolation == 2
    quick = load_scenario(REPO_ROOT / "examples" / "quick.toml")
    assert quick.solver.extrapolation == 0
    with pytest.raises(ConfigurationError, match=r"solver\.extrapolation"):
        paper.with_overrides({"solver.extrapolation": 3})


def test_the_coupled_quantities_are_measured_relative_with_a_floor_of_their_scale():
    """Wheel forces, the three rail quantities and the rail's yaw: relative measures at the
    scenario's tolerance, each on its typical magnitude, with the reference norm floored at
    one such magnitude (rail accelerations of the train-only case are 0.1 of theirs)."""
    found = {m.inputs: m for m in measures(3e-5)}
    assert set(found) == {"bridge.contact[[]*].F?", "vehicle_*.wheel[[]*].yaw",
                          *(f"vehicle_*.wheel[[]*].{p}?" for p in RAIL_SCALES)}
    assert found["bridge.contact[[]*].F?"].scale == FORCE_SCALE_N
    assert found["vehicle_*.wheel[[]*].yaw"].scale == RAIL_YAW_SCALE
    for prefix, scale in RAIL_SCALES.items():
        assert found[f"vehicle_*.wheel[[]*].{prefix}?"].scale == scale
    assert all(m.kind == "relative" and m.tolerance == 3e-5 and m.floor == RELATIVE_FLOOR == 1.0
               for m in found.values())


def test_monolithic_tolerance_is_the_key_or_a_tight_default():
    """``solver.monolithic_tolerance`` is the monolithic contact solve's tolerance; without
    it the tighter of ``solver.tolerance`` and 1e-8 (a reference solution)."""
    paper = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    assert paper.solver.contact_tolerance == 1e-5
    unset = paper.with_overrides({"solver.monolithic_tolerance": None})
    assert unset.solver.contact_tolerance == 1e-8
    assert unset.with_overrides({"solver.tolerance": 1e-10}).solver.contact_tolerance == 1e-10
    with pytest.raises(ConfigurationError, match=r"solver\.monolithic_tolerance"):
        paper.with_overrides({"solver.monolithic_tolerance": 0.0})


def test_the_monolithic_run_solves_the_contact_to_that_tolerance(monkeypatch):
    """``run_monolithic`` builds its system with ``solver.contact_tolerance``."""
    import cosim.monolithic
    from cosim.study import monolithic_backend

    built = {}

    class Stop(Exception):
        pass

    def record(*args, **kwargs):
        built.update(kwargs)
        raise Stop

    monkeypatch.setattr(cosim.monolithic, "MonolithicSystem", record)
    paper = load_scenario(REPO_ROOT / "examples" / "paper.toml").with_overrides(
        {"solver.monolithic_tolerance": 3e-6, "train.vehicles": 1})
    with pytest.raises(Stop):
        monolithic_backend.run_monolithic(plan_run(paper), None, sink=None)
    assert built["tolerance"] == 3e-6


def test_overrides_parse_toml_values():
    assert parse_override("train.vehicles=5") == ("train.vehicles", 5)
    assert parse_override("earthquake.start_s = 3.11") == ("earthquake.start_s", 3.11)
    assert parse_override("bridge.spans_m=[36, 45]") == ("bridge.spans_m", (36, 45))
    assert parse_override("train.vehicle=pioneer") == ("train.vehicle", "pioneer")
    with pytest.raises(ConfigurationError):
        parse_override("vehicles")


def test_run_and_study_take_set_and_unset():
    """``cosim run`` and ``cosim study`` read --set and --unset alike."""
    quick = load_scenario(REPO_ROOT / "examples" / "quick.toml")
    for command in ("run", "study"):
        args = build_parser().parse_args([command, "quick.toml", "--set", "train.vehicles=3",
                                          "--unset", "solver.duration_s"])
        changed = apply_overrides(quick, args)
        assert changed.train.vehicles == 3 and changed.solver.duration_s is None
        args = build_parser().parse_args([command, "quick.toml", "--unset", "train.speed"])
        with pytest.raises(ConfigurationError, match=r"train\.speed: unknown key"):
            apply_overrides(quick, args)


def test_missing_monolithic_solver_is_a_clear_configuration_error(monkeypatch):
    """The monolithic package is resolved only when asked for; without it the run stops
    with a ConfigurationError naming it."""
    import importlib

    from cosim.study import monolithic_backend

    real = importlib.import_module

    def without_monolithic(name, *args):
        if name == "cosim.monolithic":
            raise ImportError("No module named 'cosim.monolithic'")
        return real(name, *args)

    monkeypatch.setattr(monolithic_backend.importlib, "import_module", without_monolithic)
    with pytest.raises(ConfigurationError, match=r"cosim\.monolithic"):
        monolithic_backend._monolithic_module()


def test_monolithic_vehicles_start_where_the_fmus_start():
    """Vehicle m's front end starts (m − 1)·spacing behind the first one's, which is the
    overhang plus the approach before the bridge start, on the plan's line."""
    from cosim.study.monolithic_backend import vehicle_models

    sc = load_scenario(REPO_ROOT / "examples" / "quick.toml")
    plan = plan_run(sc)
    first, second = vehicle_models(plan)
    s0 = plan.line_bridge_start_m
    assert first.wheel_points(0.0).s.max() == pytest.approx(s0 - 5.0, abs=1e-9)
    assert second.wheel_points(0.0).s.max() == pytest.approx(s0 - 5.0 - 25.0, abs=1e-9)
    t_in = plan.entry_time_s
    assert first.wheel_points(t_in).s.max() == pytest.approx(s0, abs=1e-9)
