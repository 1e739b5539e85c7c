"""``cosim study --resume``: the runs completed earlier with the same scenario are kept, the
others run again."""

from __future__ import annotations

import h5py
import pytest

from cosim.paths import REPO_ROOT
from cosim.scenario import load_scenario
from cosim.study import study

QUICK = REPO_ROOT / "examples" / "quick.toml"


@pytest.fixture
def counted(monkeypatch):
    """The runs a study starts, by file name (each still run)."""
    started: list[str] = []
    real = study._run_one

    def run_one(scenario, run, path, base, progress):
        started.append(path.name)
        return real(scenario, run, path, base, progress)

    monkeypatch.setattr(study, "_run_one", run_one)
    return started


def test_resume_keeps_the_completed_runs_of_the_same_scenario(tmp_path, counted):
    """A study, then again with resume: nothing runs and the files are untouched; a run file
    marked failed runs again alone; another scenario (friction 0.4) runs everything."""
    sc = load_scenario(QUICK).with_overrides({"solver.duration_s": 0.2})
    out = tmp_path / "study"
    first = study.run_study(sc, out, starts_s=(0.1,))
    assert len(first.completed) == 4 and not first.failures and len(counted) == 4
    stamps = {p: p.stat().st_mtime_ns for p in first.run_files}
    counted.clear()
    again = study.run_study(sc, out, starts_s=(0.1,), resume=True)
    assert counted == [] and again.report is not None
    assert {p: p.stat().st_mtime_ns for p in again.run_files} == stamps
    failed = first.run_files[1]
    with h5py.File(failed, "r+") as f:
        f.attrs["status"] = "failed"
    study.run_study(sc, out, starts_s=(0.1,), resume=True)
    assert counted == [failed.name]
    counted.clear()
    study.run_study(sc.with_overrides({"train.friction": 0.4}), out, starts_s=(0.1,),
                    resume=True)
    assert sorted(counted) == sorted(p.name for p in first.run_files)


def test_resume_runs_again_the_runs_whose_vehicle_file_has_changed(tmp_path, counted, caplog):
    """The scenario names a vehicle parameter file, which the run files record with its
    digest: rewritten with the same bytes the runs are kept; with another car-body mass at
    the same path (the scenario tables unchanged) every run is run again, with a warning
    that names the file, and then kept again."""
    vehicle = tmp_path / "mine.toml"
    text = (REPO_ROOT / "vehicle_fmu" / "data" / "pioneer.toml").read_text(encoding="utf-8")
    vehicle.write_text(text, encoding="utf-8")
    sc = load_scenario(QUICK).with_overrides({"solver.duration_s": 0.2,
                                              "train.vehicle": str(vehicle)})
    out = tmp_path / "study"
    first = study.run_study(sc, out, starts_s=(0.1,))
    assert len(first.completed) == 4 and len(counted) == 4
    counted.clear()
    vehicle.write_text(text, encoding="utf-8")
    study.run_study(sc, out, starts_s=(0.1,), resume=True)
    assert counted == []
    heavier = text.replace("value = 42400.0", "value = 44400.0", 1)
    assert heavier != text
    vehicle.write_text(heavier, encoding="utf-8")
    with caplog.at_level("WARNING", logger="cosim.study.study"):
        study.run_study(sc, out, starts_s=(0.1,), resume=True)
    assert sorted(counted) == sorted(p.name for p in first.run_files)
    assert any("train.vehicle: " in r.getMessage() and "has changed" in r.getMessage()
               for r in caplog.records)
    counted.clear()
    study.run_study(sc, out, starts_s=(0.1,), resume=True)
    assert counted == []


def test_resume_runs_again_a_run_whose_record_is_now_found_elsewhere(tmp_path, counted,
                                                                     monkeypatch, caplog):
    """Record files named relative to the scenario's folder are looked for in the working
    folder first: a run read them beside the scenario; once a file of that name appears in
    the working folder (other bytes: another component), a run would read that one, so
    the runs with the earthquake run again (the train-only run reads no record and is
    kept). The shared records are copied, not changed."""
    from cosim.paths import ground_motion_dir

    shared = ground_motion_dir()
    if shared is None:
        pytest.skip("needs ../shared/ground-motions")
    names = [f"RSN96_MANAGUA_B-ESO{c}.AT2" for c in ("090", "180", "DWN")]
    base, work = tmp_path / "scenario", tmp_path / "work"
    (base / "records").mkdir(parents=True)
    (work / "records").mkdir(parents=True)
    for name in names:
        (base / "records" / name).write_bytes((shared / name).read_bytes())
    monkeypatch.chdir(work)
    sc = load_scenario(QUICK).with_overrides({
        "solver.duration_s": 0.2, "earthquake.record": "files",
        "earthquake.files": [f"records/{n}" for n in names]})
    out = tmp_path / "study"
    first = study.run_study(sc, out, base_dir=base, starts_s=())
    assert len(first.completed) == 3 and len(counted) == 3
    counted.clear()
    study.run_study(sc, out, base_dir=base, starts_s=(), resume=True)
    assert counted == []
    (work / "records" / names[0]).write_bytes((shared / names[1]).read_bytes())
    with caplog.at_level("WARNING", logger="cosim.study.study"):
        study.run_study(sc, out, base_dir=base, starts_s=(), resume=True)
    assert sorted(counted) == ["quick_coupled.h5", "quick_ec8-mass.h5"]
    assert any("earthquake.files[0]: a run now reads " in r.getMessage()
               for r in caplog.records)
