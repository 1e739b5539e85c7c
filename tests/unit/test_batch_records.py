"""Case records, result verification and the summary table (CSV and HDF5)."""

from __future__ import annotations

import csv
import math

import h5py
import numpy as np
import pytest

from cosim.batch.record import COMPLETED, FAILED, PENDING, CaseRecord, flatten_metrics
from cosim.batch.store import SweepStore, verify_result
from cosim.batch.summary import read_summary, write_summary
from cosim.batch.testing import write_metrics_file
from cosim.input_record import ATTRIBUTE, input_record


def _records() -> list[CaseRecord]:
    return [
        CaseRecord("a-1", {"train.speed_kmh": 100.0, "earthquake.record": "synthetic"},
                   COMPLETED, wall_time_s=1.5, metrics={"peak_m": 0.012, "wheel": 3},
                   result="a-1.h5"),
        CaseRecord("b-2", {"train.speed_kmh": -5.0, "earthquake.record": "files"}, FAILED,
                   error="ConfigurationError: speed", traceback="Traceback\n  line 1\n",
                   wall_time_s=0.01),
        CaseRecord("c-3", {"train.speed_kmh": 140.0, "earthquake.record": "synthetic"},
                   PENDING),
    ]


def test_record_round_trips_through_json_with_nan():
    record = CaseRecord("x", {"k.v": 1.0}, COMPLETED, wall_time_s=math.nan,
                        metrics={"m": math.inf, "n": 2.5})
    back = CaseRecord.from_json(record.to_json())
    assert math.isnan(back.wall_time_s) and math.isnan(back.metrics["m"])
    assert back.metrics["n"] == 2.5 and back.parameters == {"k.v": 1.0}


def test_nested_metrics_flatten_to_dotted_python_scalars():
    flat = flatten_metrics({"qp": {"max": np.float64(0.4), "vehicle": np.int64(3)},
                            "ok": True, "where": "span 2", "arr": np.arange(2),
                            "losses": [{"wheel": 1}], "bridge": None})
    assert flat == {"qp.max": 0.4, "qp.vehicle": 3, "ok": True, "where": "span 2",
                    "arr": "[0 1]", "losses": '[{"wheel": 1}]', "bridge": None}
    assert type(flat["qp.max"]) is float and type(flat["qp.vehicle"]) is int


def test_verify_result_accepts_completed_and_refuses_broken_files(tmp_path):
    good = tmp_path / "good.h5"
    write_metrics_file(good, {"m": 1.0}, np.arange(10_000.0))
    assert verify_result(good)
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    assert not verify_result(truncated)
    assert not verify_result(tmp_path / "missing.h5")
    marked = tmp_path / "marked.h5"
    with h5py.File(marked, "w") as h5:
        h5.attrs["status"] = "failed"
    assert not verify_result(marked)
    unmarked = tmp_path / "unmarked.h5"
    with h5py.File(unmarked, "w") as h5:
        h5["x"] = 1.0
    assert verify_result(unmarked)


def test_store_counts_a_case_done_only_with_record_and_verified_result(tmp_path):
    store = SweepStore(tmp_path)
    store.create()
    record = _records()[0]
    store.record_path("a-1").write_text(record.to_json())
    assert store.completed_record("a-1") is None  # no result file yet
    write_metrics_file(store.result_path("a-1"), {"peak_m": 0.012})
    assert store.completed_record("a-1") == record
    store.record_path("a-1").write_text("{ not json")
    assert store.completed_record("a-1") is None


def test_summary_round_trips_through_hdf5_and_csv(tmp_path):
    records = _records()
    csv_path, h5_path = write_summary(tmp_path, records, ["train.speed_kmh",
                                                          "earthquake.record"], {"sweep": "s"})
    table = read_summary(h5_path)
    assert table.name == "s" and table.case_id == ["a-1", "b-2", "c-3"]
    assert table.status == [COMPLETED, FAILED, PENDING]
    np.testing.assert_array_equal(table.parameters["train.speed_kmh"], [100.0, -5.0, 140.0])
    assert list(table.parameters["earthquake.record"]) == ["synthetic", "files", "synthetic"]
    np.testing.assert_array_equal(table.metrics["peak_m"], [0.012, np.nan, np.nan])
    assert table.traceback[1] == "Traceback\n  line 1\n"
    assert table.row("a-1")["wheel"] == 3.0
    with h5py.File(h5_path) as h5:
        assert (h5.attrs["n_completed"], h5.attrs["n_failed"], h5.attrs["n_pending"]) == (
            1, 1, 1)
    with csv_path.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [r["status"] for r in rows] == [COMPLETED, FAILED, PENDING]
    assert float(rows[0]["peak_m [m]"]) == 0.012 and rows[1]["peak_m [m]"] == ""
    assert rows[1]["traceback"] == "Traceback\n  line 1\n"
    assert rows[2]["wall_time_s [s]"] == ""


def test_a_summary_write_interrupted_with_its_file_open_does_not_block_the_next(
        tmp_path, monkeypatch):
    """Ctrl-C in the middle of writing summary.h5 that leaves the half-written file open (as
    h5py can while objects of it live on in the traceback being handled; here a second
    handle keeps it open): the summary of before stays as it was, no temporary file is
    left, and the next write, made while handling the interrupt as the sweep runner does,
    succeeds (with one temporary name for all writes it failed: "unable to truncate a file
    which is already open")."""
    import cosim.batch.summary as summary_module

    keys = ["train.speed_kmh", "earthquake.record"]
    records = _records()
    _, h5_path = write_summary(tmp_path, records[:1], keys, {"sweep": "s"})
    real = summary_module._write_column
    still_open = []

    def interrupted(group, name, values):
        real(group, name, values)
        still_open.append(h5py.File(group.file.filename, "r"))
        raise KeyboardInterrupt

    monkeypatch.setattr(summary_module, "_write_column", interrupted)
    try:
        write_summary(tmp_path, records, keys, {"sweep": "s"})
    except KeyboardInterrupt:
        assert read_summary(h5_path).case_id == ["a-1"]
        monkeypatch.setattr(summary_module, "_write_column", real)
        write_summary(tmp_path, records, keys, {"sweep": "s"})
    else:
        pytest.fail("the write was not interrupted")
    assert read_summary(h5_path).case_id == ["a-1", "b-2", "c-3"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv", "summary.h5"]
    for handle in still_open:
        handle.close()


def test_reading_something_else_as_a_summary_is_refused(tmp_path):
    path = tmp_path / "other.h5"
    write_metrics_file(path, {"m": 1.0})
    with pytest.raises(ValueError, match="not a sweep summary"):
        read_summary(path)


def test_run_metrics_named_like_case_columns_get_their_own_columns(tmp_path):
    """The default metrics reader returns the run file's own ``status`` and ``wall_time_s``:
    in the flat table they are ``run_status`` and ``run_wall_time_s``, so no CSV column name
    appears twice and the case's worker wall time (30 s) is not replaced by the run's
    (12.5 s), neither in CSV nor in ``SummaryTable.row``; HDF5 keeps the metric names. The
    CSV names carry the units their keys give, only for numbers (the run's ``status`` is
    text)."""
    metrics = {"bridge.vertical.peak_m": 0.008, "status": "completed", "wall_time_s": 12.5,
               "macro_steps": 315, "run_status": "odd"}
    records = [CaseRecord("a-1", {"train.speed_kmh": 100.0}, COMPLETED, wall_time_s=30.0,
                          metrics=metrics, result="a-1.h5"),
               CaseRecord("b-2", {"train.speed_kmh": 0.0}, FAILED, error="E: bad",
                          wall_time_s=0.5)]
    csv_path, h5_path = write_summary(tmp_path, records, ["train.speed_kmh"])
    with csv_path.open(newline="") as stream:
        header = next(csv.reader(stream))
    assert len(header) == len(set(header)), header
    assert header == ["case_id", "train.speed_kmh [km/h]", "status", "error",
                      "wall_time_s [s]", "bridge.vertical.peak_m [m]", "run_run_status",
                      "run_wall_time_s [s]", "macro_steps", "run_status", "traceback"]
    with csv_path.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert rows[0]["wall_time_s [s]"] == "30.0" and rows[0]["run_wall_time_s [s]"] == "12.5"
    assert rows[0]["status"] == COMPLETED and rows[0]["run_run_status"] == "completed"
    assert rows[0]["run_status"] == "odd"
    assert rows[1]["status"] == FAILED and rows[1]["run_wall_time_s [s]"] == ""
    table = read_summary(h5_path)
    assert sorted(table.metrics) == sorted(metrics)
    row = table.row("a-1")
    assert row["wall_time_s"] == 30.0 and row["run_wall_time_s"] == 12.5
    assert row["status"] == COMPLETED and row["run_run_status"] == "completed"
    assert row["run_status"] == "odd" and row["macro_steps"] == 315.0
    assert set(row) == {name.partition(" [")[0] for name in header}
    failed = table.row("b-2")
    assert failed["status"] == FAILED and failed["wall_time_s"] == 0.5


def test_store_runs_a_case_again_when_an_input_it_recorded_has_changed(tmp_path):
    """A completed case whose result file records its input files (as cosim's run files do)
    is done while they hold the same bytes, and is run again when one changed or is gone; a
    result file that records none (another kind of runner) is done as before."""
    store = SweepStore(tmp_path / "sweep")
    store.create()
    record = _records()[0]
    store.record_path("a-1").write_text(record.to_json())
    write_metrics_file(store.result_path("a-1"), {"peak_m": 0.012})
    assert store.completed_record("a-1") == record  # records no inputs
    motion = tmp_path / "record.AT2"
    motion.write_text("0.1 0.2\n")
    with h5py.File(store.result_path("a-1"), "r+") as h5:
        h5.attrs[ATTRIBUTE] = input_record({"earthquake.files[0]": motion})
    assert store.completed_record("a-1") == record
    motion.write_text("0.1 0.3\n")
    assert store.completed_record("a-1") is None
    motion.unlink()
    assert store.completed_record("a-1") is None


def test_the_csv_names_give_the_car_body_peaks_their_unit(tmp_path):
    """The car-body peaks' keys end in ``.abs``/``.value`` and say no unit: the CSV names
    them with m/s², as the HDF5 ``unit`` attribute; a ratio stays bare."""
    metrics = {"carbody_vertical.abs": 1.25, "carbody_lateral.value": -0.5,
               "offload.max": 0.58}
    records = [CaseRecord("a-1", {}, COMPLETED, wall_time_s=1.0, metrics=metrics)]
    csv_path, h5_path = write_summary(tmp_path, records, [])
    with csv_path.open(newline="", encoding="utf-8") as stream:
        header = next(csv.reader(stream))
    assert header[4:7] == ["carbody_vertical.abs [m/s²]", "carbody_lateral.value [m/s²]",
                           "offload.max"]
    with h5py.File(h5_path) as h5:
        assert h5["metrics/carbody_vertical.abs"].attrs["unit"] == "m/s²"
        assert "unit" not in h5["metrics/offload.max"].attrs
