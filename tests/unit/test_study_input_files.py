"""The files a run reads (``cosim.study.input_files.run_input_files``): found as the run
finds them, only those the case reads."""

from __future__ import annotations

import shutil

from cosim.paths import REPO_ROOT
from cosim.scenario import load_scenario
from cosim.study.input_files import run_input_files
from cosim.study.run import anchored_vehicle_file
from cosim.study.setup import plan_run

QUICK = REPO_ROOT / "examples" / "quick.toml"


def test_record_and_vehicle_files_are_found_beside_the_scenario(tmp_path):
    """Record files named relative to the scenario's folder resolve there; a case without
    an earthquake reads none; the synthetic record reads no file; the vehicle parameter
    file is listed in every case (it places the train, also in the bridge-alone case)."""
    folder = tmp_path / "scenario"
    (folder / "records").mkdir(parents=True)
    names = [f"records/R-{c}.AT2" for c in ("090", "180", "DWN")]
    for name in names:
        (folder / name).write_text("header\n")
    shutil.copy(REPO_ROOT / "vehicle_fmu" / "data" / "pioneer.toml", folder / "mine.toml")
    sc = anchored_vehicle_file(load_scenario(QUICK).with_overrides(
        {"earthquake.record": "files", "earthquake.files": names,
         "train.vehicle": "mine.toml"}), folder)
    coupled = run_input_files(plan_run(sc, "coupled"), folder, None)
    assert coupled == {**{f"earthquake.files[{i}]": folder / n for i, n in enumerate(names)},
                       "train.vehicle": folder / "mine.toml"}
    assert run_input_files(plan_run(sc, "train-only"), folder, None) == {
        "train.vehicle": folder / "mine.toml"}
    synthetic = sc.with_overrides({"earthquake.record": "synthetic", "earthquake.files": []})
    assert run_input_files(plan_run(synthetic, "coupled"), folder, None) == {
        "train.vehicle": folder / "mine.toml"}


def test_a_vehicle_fmu_is_listed_only_in_a_case_with_vehicles(tmp_path):
    """The bridge-alone case (ec8-mass) checks a vehicle FMU but never runs it: a changed
    FMU must not make it run again."""
    from types import SimpleNamespace

    fmu = tmp_path / "mine.fmu"
    fmu.write_bytes(b"PK")
    sc = load_scenario(QUICK)
    located = SimpleNamespace(path=fmu)
    assert run_input_files(plan_run(sc, "coupled"), tmp_path, located) == {
        "train.vehicle_fmu": fmu}
    assert run_input_files(plan_run(sc, "ec8-mass"), tmp_path, located) == {}
