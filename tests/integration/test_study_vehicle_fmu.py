"""A third-party vehicle FMU in a study run (``train.vehicle_fmu``): the C vehicle
(``fmus/vehicle_c``, a vertical-plane model with the Pioneer masses, none of the interface's
optional variables and no floor accelerations) runs the quick scenario through the same
study code as the project's vehicle."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import ConfigurationError
from cosim.paths import DEFAULT_FMU_DIR, REPO_ROOT
from cosim.results import RunFile
from cosim.scenario import load_scenario
from cosim.study.cosim_backend import third_party_start_values
from cosim.study.fmus import STUDY_PARAMETERS, project_fmus, third_party_vehicle
from cosim.study.run import run_scenario
from cosim.study.setup import plan_run
from vehicle_fmu.parameters import VehicleParameters

QUICK = REPO_ROOT / "examples" / "quick.toml"
WINDOW = {"solver.duration_s": 2.0}


@pytest.fixture(scope="module")
def c_vehicle():
    project_fmus(16)  # builds the C vehicle too
    return DEFAULT_FMU_DIR / "vehicle_c.fmu"


@pytest.fixture(scope="module")
def runs(c_vehicle, tmp_path_factory):
    """Case (i) of the quick scenario (2 vehicles, 2 s) with the C vehicle and with the
    project's vehicle."""
    out = tmp_path_factory.mktemp("vehicle_fmu")
    base = load_scenario(QUICK).with_overrides(WINDOW)
    third = run_scenario(base.with_overrides({"train.vehicle_fmu": str(c_vehicle)}),
                         out / "c.h5", case="train-only")
    project = run_scenario(base, out / "project.h5", case="train-only")
    return third, project


def test_the_c_vehicle_runs_the_study_case_with_its_own_weight(runs):
    """The run completes; each wheel carries an eighth of the vehicle's weight at the start
    (the C vehicle lumps both sides and ignores the cant: m·g/8 to 1e-9); the comfort
    accelerations it does not provide are NaN."""
    third, _ = runs
    mass = VehicleParameters.load("pioneer").total_mass
    with RunFile(third) as run:
        assert run.status == "completed"
        np.testing.assert_allclose(run.signal("vehicle_01/P")[0], mass * 9.81 / 8, rtol=1e-9)
        assert np.isnan(run.signal("vehicle_02/carbody_az")).all()
        assert np.isnan(run.signal("vehicle_02/wheelset_dy")).all()  # no wheelset[w].dy
        assert run.metrics()["train"]["wheelset_lateral"] is None


def test_the_bridge_carries_the_c_train_as_it_carries_the_project_train(runs):
    """The deck midpoint's vertical motion under the two trains agrees within 2 % of its
    peak (measured 0.54 %): the same masses, and the 3D vehicle's wheel loads normal to the
    canted track are 1.03 % higher (cant and curving, cos φ + v²/(gR)·sin φ)."""
    third, project = runs
    with RunFile(third) as a, RunFile(project) as b:
        np.testing.assert_array_equal(a.time, b.time)
        x, y = a.signal("bridge/midpoint_uz"), b.signal("bridge/midpoint_uz")
        assert np.abs(y).max() > 1e-4
        assert np.abs(x - y).max() <= 0.02 * np.abs(y).max()


def test_the_study_sets_the_documented_parameters_only():
    """``s_front0`` is each vehicle's own front end, ``bridge_length`` the track's arc length
    on the bridge (track 1, 2.25 m inside the 750 m curve: 207·(1 − 2.25/750) m), and only
    the parameters an FMU declares are set."""
    plan = plan_run(load_scenario(QUICK), "coupled")
    values = third_party_start_values(plan, 2, set(STUDY_PARAMETERS))
    assert set(values) == set(STUDY_PARAMETERS)
    assert values["s_front0"] == plan.s_front0_m - plan.scenario.train.spacing_m
    assert values["speed"] == plan.speed_mps and values["track"] == plan.track_index
    assert math.isclose(values["bridge_length"], 207.0 * (1 - 2.25 / 750.0), rel_tol=1e-9)
    assert third_party_start_values(plan, 1, {"speed"}) == {"speed": plan.speed_mps}


def test_a_bad_vehicle_fmu_is_refused_before_the_run(c_vehicle, tmp_path, capsys):
    """A missing file, an FMU that is not a vehicle of the interface (the bridge FMU) and the
    monolithic solver are refused with the key named, and no run file is written."""
    train = load_scenario(QUICK).train
    with pytest.raises(ConfigurationError, match="no such file"):
        third_party_vehicle(replace(train, vehicle_fmu="missing.fmu"), tmp_path)
    bridge = DEFAULT_FMU_DIR / "bridge.fmu"
    with pytest.raises(ConfigurationError, match="not a conforming vehicle FMU") as info:
        third_party_vehicle(replace(train, vehicle_fmu=str(bridge)), None)
    assert info.value.problems == [
        "declares none of the 112 variables the vehicle interface requires ('wheel[1].s' "
        "(output Real), …): not a vehicle FMU; it declares contact[…] variables: a bridge "
        "FMU?"]  # one line, not 112
    out = tmp_path / "mono.h5"
    status = main(["run", str(QUICK), "--solver", "monolithic", "-o", str(out),
                   "--no-progress", "--set", f"train.vehicle_fmu={c_vehicle}"])
    assert status == 2
    assert "train.vehicle_fmu: the monolithic solver" in capsys.readouterr().err
    assert not out.exists()


def test_the_run_plan_takes_the_geometry_of_the_vehicle_fmu(c_vehicle, tmp_path, caplog,
                                                            monkeypatch):
    """The train is placed and the run timed with the FMU's own wheel positions (read after
    initialising it with s_front0 = 0), not with ``train.vehicle``'s: with a parameter set
    whose bogies are 2 m closer to the centre than the C vehicle's, the C vehicle's first
    wheel still enters the bridge at τ = 0 (the first sample on the bridge; one step is
    10 ms) and its second wheelset 2.5 m (its wheelbase, 0.075 s) later. Without that
    reading (an FMU without ``s_front0``), the plan would be 2 m off, and the run warns:
    τ = −2 m / 33.33 m/s = −0.060 s."""
    text = (REPO_ROOT / "vehicle_fmu" / "data" / "pioneer.toml").read_text(encoding="utf-8")
    old = 'semi_spacing = { value = 9.0'
    assert text.count(old) == 1
    shorter = tmp_path / "shorter.toml"
    shorter.write_text(text.replace(old, 'semi_spacing = { value = 7.0'), encoding="utf-8")
    base = load_scenario(QUICK).with_overrides({
        "solver.duration_s": 0.1, "train.vehicle_fmu": str(c_vehicle),
        "train.vehicle": str(shorter)})
    with caplog.at_level("WARNING", logger="cosim.study.cosim_backend"):
        run = run_scenario(base, tmp_path / "r.h5", case="train-only")
    assert "enters the bridge" not in caplog.text
    with RunFile(run) as r:
        t, on = r.time, r.signal("vehicle_01/on_bridge")
        assert t[np.argmax(on[:, 0])] == pytest.approx(0.0, abs=1e-12)
        assert t[np.argmax(on[:, 2])] == pytest.approx(0.08, abs=1e-9)  # first sample ≥ 0.075
    monkeypatch.setattr("cosim.study.fmus.wheelset_span", lambda vehicle: None)
    with caplog.at_level("WARNING", logger="cosim.study.cosim_backend"):
        run_scenario(base.with_overrides({"solver.duration_s": 0.02}), tmp_path / "s.h5",
                     case="train-only")
    assert "enters the bridge at analysis time -0.060 s instead of 0" in caplog.text


def test_a_study_refuses_a_bad_vehicle_fmu_before_any_run(tmp_path, capsys):
    """``cosim study`` and the case without vehicles (ec8-mass) check the key too: exit
    status 2, the reason printed, no run file, no figure."""
    out = tmp_path / "study"
    status = main(["study", str(QUICK), "--out", str(out), "--no-progress",
                   "--set", "train.vehicle_fmu=missing.fmu"])
    assert status == 2
    assert "train.vehicle_fmu: no such file 'missing.fmu'" in capsys.readouterr().err
    assert not out.exists() or not any(out.rglob("*.h5"))
    status = main(["run", str(QUICK), "--case", "ec8-mass", "-o", str(tmp_path / "e.h5"),
                   "--no-progress", "--set", "train.vehicle_fmu=missing.fmu"])
    assert status == 2 and not (tmp_path / "e.h5").exists()
