"""Record files of a sweep's cases: found relative to the base scenario, as ``cosim run``
finds them, by the batch run and by a later ``cosim run OUT/cases/<id>.toml``.

The records are three small AT2 files written here (no shared data); the shared
ground-motion folder is replaced by a temporary one or switched off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cosim.ground_motion.builder as builder
from cosim.batch.case import (
    anchored_record_files,
    anchored_vehicle_fmu,
    run_case,
    write_case_scenario,
)
from cosim.batch.execution import _submit
from cosim.batch.record import COMPLETED
from cosim.batch.store import SweepStore
from cosim.batch.sweep import Case, load_sweep
from cosim.errors import RecordError
from cosim.ground_motion import load_ground_motion
from cosim.paths import REPO_ROOT
from cosim.scenario import load_scenario
from cosim.study.ground import run_ground_motion
from cosim.study.setup import plan_run

QUICK = REPO_ROOT / "examples" / "quick.toml"
NAMES = ("TEST-LAB090.AT2", "TEST-LAB180.AT2", "TEST-LABDWN.AT2")
RUNNER = "cosim.batch.testing:passage_runner"
METRICS = "cosim.batch.testing:read_metrics_file"


def _write_at2(path: Path, component: str, amplitude_g: float) -> Path:
    """A 2 Hz sine of ``amplitude_g`` [g], 400 samples at 0.01 s, in PEER AT2 format."""
    dt, n = 0.01, 400
    values = amplitude_g * np.sin(2 * np.pi * 2.0 * np.arange(n) * dt)
    fields = [f"{v:15.7E}" for v in values]
    lines = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        f"Test event, 1/1/2000, Lab, {component}",
        "ACCELERATION TIME SERIES IN UNITS OF G",
        f"NPTS=   {n}, DT=   .0100 SEC,",
    ]
    lines += ["".join(fields[i : i + 5]) for i in range(0, n, 5)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def _write_records(folder: Path) -> None:
    for name, component, amplitude in zip(NAMES, ("90", "180", "DWN"), (0.1, 0.05, 0.02),
                                          strict=True):
        _write_at2(folder / name, component, amplitude)


def _base(files: list[str]):
    return load_scenario(QUICK).with_overrides({"earthquake.record": "files",
                                                "earthquake.files": files})


@pytest.fixture
def no_shared(monkeypatch, tmp_path):
    """No shared ground-motion folder, and a working folder that holds no records."""
    monkeypatch.setattr(builder, "ground_motion_dir", lambda: None)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)


def test_a_case_file_finds_records_given_relative_to_the_base_scenario(tmp_path, no_shared):
    """Records in ``base/records/``, named ``records/<file>`` in the base scenario: the case
    file in ``out/cases/`` loads the same motion, with the lookup of ``cosim run`` (relative
    to the scenario file's folder), as the base scenario does from its own folder."""
    base_dir = tmp_path / "base"
    _write_records(base_dir / "records")
    base = _base([f"records/{name}" for name in NAMES])
    store = SweepStore(tmp_path / "out")
    store.create()
    case = Case("speed-100", {"train.speed_kmh": 100}, {"train.speed_kmh": 100})
    path = write_case_scenario(case, base, store, base_dir)
    written = load_scenario(path)
    assert written.train.speed_kmh == 100.0
    assert [Path(f) for f in written.earthquake.files] == [
        (base_dir / "records" / name).resolve() for name in NAMES]
    # what `cosim run OUT/cases/<id>.toml` and the batch runner do: look up from its folder
    from_case = run_ground_motion(plan_run(written), path.parent)
    from_base = run_ground_motion(plan_run(base.with_overrides({"train.speed_kmh": 100})),
                                  base_dir)
    np.testing.assert_array_equal(from_case.acceleration_enu, from_base.acceleration_enu)
    assert from_case.sources == NAMES


def test_run_case_writes_case_files_whose_records_load(tmp_path, no_shared):
    """Through :func:`run_case` (the task of a sweep) with the base scenario's folder."""
    base_dir = tmp_path / "base"
    _write_records(base_dir)
    base = _base(list(NAMES))
    case = Case("speed-120", {"train.speed_kmh": 120}, {"train.speed_kmh": 120})
    record = run_case(case, base, str(tmp_path / "out"), RUNNER, METRICS, base_dir=base_dir)
    assert record.status == COMPLETED, record.traceback
    path = SweepStore(tmp_path / "out").scenario_path(case.case_id)
    files = load_scenario(path).earthquake.files
    motion = load_ground_motion("files", files, base_dir=path.parent)
    assert motion.sources == NAMES


def test_a_sweep_submits_its_cases_with_the_base_scenario_folder(tmp_path):
    """The sweep hands each case the folder of its base scenario file (resolved)."""
    base_dir = tmp_path / "scenarios"
    base_dir.mkdir()
    (base_dir / "base.toml").write_text(QUICK.read_text())
    sweep_path = tmp_path / "sweep.toml"
    sweep_path.write_text('[sweep]\nname = "s"\nbase = "scenarios/base.toml"\n'
                          '[parameters]\n"train.speed_kmh" = [100, 120]\n')
    sweep = load_sweep(sweep_path)

    class Client:
        def __init__(self):
            self.calls = []

        def submit(self, function, *args, **kwargs):
            self.calls.append((function, args, kwargs))
            return object()

    client = Client()
    _submit(client, sweep, SweepStore(tmp_path / "out"), list(sweep.cases))
    assert len(client.calls) == 2
    for function, args, _ in client.calls:
        assert function is run_case
        assert Path(args[5]) == base_dir.resolve()


def test_shared_names_stay_bare_and_missing_files_name_the_base_folder(tmp_path, monkeypatch):
    """A bare name found only in the shared folder is kept (found there from anywhere); a
    file found nowhere is written under the base folder, so the run's error names it;
    absolute names and synthetic records are left alone."""
    shared = tmp_path / "shared"
    _write_records(shared)
    monkeypatch.setattr(builder, "ground_motion_dir", lambda: shared)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    base_dir = tmp_path / "base"
    base_dir.mkdir()
    absolute = str(shared / NAMES[2])
    scenario = anchored_record_files(_base([NAMES[0], "MISSING.AT2", absolute]), base_dir)
    assert scenario.earthquake.files == (NAMES[0], str(base_dir.resolve() / "MISSING.AT2"),
                                         absolute)
    with pytest.raises(RecordError, match=str(base_dir.resolve() / "MISSING.AT2")):
        load_ground_motion("files", scenario.earthquake.files, base_dir=elsewhere)
    synthetic = load_scenario(QUICK).with_overrides({"earthquake.files": ["records/X.AT2"]})
    assert anchored_record_files(synthetic, base_dir) is synthetic


def test_a_relative_vehicle_fmu_is_fixed_to_the_base_scenarios_folder(tmp_path, monkeypatch):
    """``train.vehicle_fmu`` (and ``train.vehicle_mapping``) relative to the base scenario's
    folder becomes absolute in a case's scenario (which is written to OUT/cases); an
    absolute one and none stay; a file found nowhere becomes the base folder's, so the
    run's error names it."""
    base_dir = tmp_path / "base"
    base_dir.mkdir()
    (base_dir / "veh.fmu").write_bytes(b"PK")
    monkeypatch.chdir(tmp_path)
    quick = load_scenario(QUICK)
    fixed = anchored_vehicle_fmu(quick.with_overrides({"train.vehicle_fmu": "veh.fmu"}),
                                 base_dir)
    assert fixed.train.vehicle_fmu == str((base_dir / "veh.fmu").resolve())
    absolute = quick.with_overrides({"train.vehicle_fmu": "/opt/v.fmu"})
    assert anchored_vehicle_fmu(absolute, base_dir) is absolute
    assert anchored_vehicle_fmu(quick, base_dir) is quick
    missing = anchored_vehicle_fmu(quick.with_overrides({"train.vehicle_fmu": "no.fmu"}),
                                   base_dir)
    assert missing.train.vehicle_fmu == str((base_dir / "no.fmu").resolve())
    (base_dir / "names.toml").write_text("[variables]\n", encoding="utf-8")
    mapped = anchored_vehicle_fmu(quick.with_overrides({"train.vehicle_fmu": "/opt/v.fmu",
                                                        "train.vehicle_mapping": "names.toml"}),
                                  base_dir)
    assert mapped.train.vehicle_fmu == "/opt/v.fmu"
    assert mapped.train.vehicle_mapping == str((base_dir / "names.toml").resolve())
