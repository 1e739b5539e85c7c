"""Run files: what the writer stores is what the reader returns, and bad files are refused."""

from __future__ import annotations

import subprocess
import sys

import h5py
import numpy as np
import pytest

from cosim.results import RunFile, RunFileError, RunMetadata, RunWriter, layout, samples_written
from cosim.results.metadata import SOFTWARE
from cosim.results.writer import previous_run_path

STEP_S = 0.002


def _meta(**changes) -> RunMetadata:
    base = dict(
        scenario_toml='[scenario]\nname = "t"\ncase = "coupled"\n',
        record_label="synthetic Kanai–Tajimi (seed 1972)",
        record_synthetic=True,
        solver="cosim",
        step_s=STEP_S,
        case="coupled",
        earthquake_start_s=3.11,
        name="t",
    )
    base.update(changes)
    return RunMetadata(**base)


def _step_values(k: int, n_vehicles: int) -> dict[str, np.ndarray]:
    """Values of step k, each a distinct closed-form function of k and of the column."""
    t = k * STEP_S
    values = {
        "bridge/midpoint_uz": -1e-3 * np.sin(t),
        "bridge/midpoint_ur": 2e-3 * np.cos(t),
        "ground/a_east": 0.1 * k,
        "ground/a_north": -0.2 * k,
        "ground/a_up": 0.05 * k,
        "coupling/iterations": 1 + k % 4,
        "coupling/residual": 10.0 ** -(k % 7),
    }
    for m in range(1, n_vehicles + 1):
        g = layout.vehicle_group(m)
        values[f"{g}/carbody_az"] = np.array([1.0, 2.0, 3.0]) * t * m
        values[f"{g}/carbody_ay"] = -np.array([1.0, 2.0, 3.0]) * t * m
        values[f"{g}/P"] = 7e4 + np.arange(8) * k
        values[f"{g}/Q"] = 1e3 - np.arange(8) * k
        values[f"{g}/on_bridge"] = (np.arange(8) + k) % 2 == 0
        values[f"{g}/contact"] = np.ones(8, bool)
        values[f"{g}/wheelset_dy"] = -0.03 + 1e-4 * k * (np.arange(4) + m)
    return values


def _write(path, n_steps=50, n_vehicles=2, block=False):
    with RunWriter(path, _meta()) as writer:
        writer.define_all(layout.standard_signals(n_vehicles))
        writer.define_constant("vehicle_01/P_static", np.full(8, 7e4), "N", "static loads")
        writer.define_constant("vehicle_02/P_static", np.full(8, 7e4), "N", "static loads")
        if block:
            steps = [_step_values(k, n_vehicles) for k in range(n_steps)]
            stacked = {key: np.stack([s[key] for s in steps]) for key in steps[0]}
            writer.append_block(np.arange(n_steps) * STEP_S, stacked)
        else:
            for k in range(n_steps):
                writer.append(k * STEP_S, _step_values(k, n_vehicles))
    return path


def test_round_trip_of_signals_units_and_attributes(tmp_path):
    """Every appended value comes back exactly (float64 storage), on the integer time grid."""
    path = _write(tmp_path / "run.h5")
    with RunFile(path) as run:
        assert run.status == "completed"
        assert run.attr("format") == "cosim-run" and run.attr("layout_version") == 1
        assert run.record_label == "synthetic Kanai–Tajimi (seed 1972)"
        assert run.attr("solver") == "cosim" and run.step_s == STEP_S
        assert run.case == "coupled" and run.earthquake_start_s == 3.11
        for name in SOFTWARE:
            assert run.attr(f"version_{name}")
        assert run.attr("created_utc") and run.attr("wall_time_s") >= 0
        np.testing.assert_array_equal(run.time, np.arange(50) * STEP_S)
        for k in (0, 17, 49):
            for key, value in _step_values(k, 2).items():
                np.testing.assert_array_equal(run.signal(key)[k], value)
        assert run.signal("vehicle_01/on_bridge").dtype == bool
        assert run.signal("vehicle_02/P").shape == (50, 8)
        assert run.unit("vehicle_01/P") == "N" and run.unit("bridge/midpoint_ur") == "m"
        assert "away from the curve centre" in run.description("bridge/midpoint_ur")
        np.testing.assert_array_equal(run.constant("vehicle_01/P_static"), np.full(8, 7e4))
        assert run.vehicle_groups() == ["vehicle_01", "vehicle_02"]
        assert "vehicle_01/P_static" not in run.signal_keys()
        coupling = run.metrics()["coupling"]
        # over the macro steps k = 1..49 (sample 0 is the initial state): 1 + k % 4 sums to
        # 13·2 + 12·3 + 12·4 + 12·1 = 122
        assert coupling["max_iterations"] == 4
        assert coupling["mean_iterations"] == pytest.approx(122 / 49, rel=1e-15)
        assert coupling["max_residual"] == 1.0  # k = 7


def test_block_append_equals_step_append(tmp_path):
    """append_block stores the same arrays as one append per step."""
    a = _write(tmp_path / "a.h5", block=False)
    b = _write(tmp_path / "b.h5", block=True)
    with RunFile(a) as ra, RunFile(b) as rb:
        assert ra.signal_keys() == rb.signal_keys()
        for key in ra.signal_keys():
            np.testing.assert_array_equal(ra.signal(key), rb.signal(key))


def test_writer_refuses_incomplete_or_misshapen_samples(tmp_path):
    with RunWriter(tmp_path / "run.h5", _meta()) as writer:
        writer.define_all(layout.bridge_signals())
        with pytest.raises(RunFileError, match=r"missing signals \['bridge/midpoint_ur'\]"):
            writer.append(0.0, {"bridge/midpoint_uz": 0.0})
        with pytest.raises(RunFileError, match="undeclared signals"):
            writer.append(0.0, {"bridge/midpoint_uz": 0, "bridge/midpoint_ur": 0, "x/y": 1})
        with pytest.raises(RunFileError, match="sample shape"):
            writer.append(0.0, {"bridge/midpoint_uz": [0, 1], "bridge/midpoint_ur": 0})
        with pytest.raises(RunFileError, match="declared twice"):
            writer.define("bridge/midpoint_uz", "m", "again")
        with pytest.raises(RunFileError, match="is not '<group>/<name>'"):
            writer.define("midpoint", "m", "no group")
        writer.append(0.0, {"bridge/midpoint_uz": 0.0, "bridge/midpoint_ur": 0.0})
        with pytest.raises(RunFileError, match="after the first append"):
            writer.define(layout.ground_signals()[0])


def test_exception_in_block_marks_the_run_failed(tmp_path):
    """Leaving the writer by an exception keeps the samples and records the error."""
    path = tmp_path / "run.h5"
    with pytest.raises(RuntimeError), RunWriter(path, _meta()) as writer:
        writer.define_all(layout.bridge_signals())
        for k in range(5):
            writer.append(k * STEP_S, {"bridge/midpoint_uz": k, "bridge/midpoint_ur": -k})
        raise RuntimeError("bridge step diverged at t = 0.01 s")
    with RunFile(path) as run:
        assert run.status == "failed"
        assert run.attr("error") == "RuntimeError: bridge step diverged at t = 0.01 s"
        np.testing.assert_array_equal(run.signal("bridge/midpoint_ur"), -np.arange(5.0))


def test_a_failed_write_keeps_its_samples_for_the_next_flush(tmp_path, monkeypatch):
    """A write that fails part-way through a flush (a full disk) empties no buffer: the run
    ends with its own error, the file says failed and why, and the flush that follows
    writes every sample. (The buffers used to be emptied signal by signal, so the next flush
    failed on empty ones and the file stayed ``running``.)"""
    path = tmp_path / "disk_full.h5"
    writer = RunWriter(path, _meta(), flush_interval_s=1e9)
    writer.define_all(layout.bridge_signals())
    for k in range(5):
        writer.append(k * STEP_S, {"bridge/midpoint_uz": k, "bridge/midpoint_ur": -k})
    real_setitem = h5py.Dataset.__setitem__
    failures = iter([OSError("No space left on device")])

    def full_disk(ds, key, value):
        if ds.name == "/signals/bridge/midpoint_ur":
            error = next(failures, None)
            if error is not None:
                raise error
        real_setitem(ds, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", full_disk)
    with pytest.raises(OSError, match="No space left"):
        writer.flush()
    writer.close("failed", error="RuntimeError: the disk filled up")
    with RunFile(path) as run:
        assert run.status == "failed" and run.attr("error") == "RuntimeError: the disk filled up"
        np.testing.assert_array_equal(run.signal("bridge/midpoint_ur"), -np.arange(5.0))
        np.testing.assert_array_equal(run.time, np.arange(5) * STEP_S)


def test_a_failed_event_write_adds_no_row_when_it_is_repeated(tmp_path, monkeypatch):
    """An event table grown by a flush whose write then failed: the next flush writes the
    rows where they belong, with no row of fill values before them (the table's length
    would have put them after the grown, empty one)."""
    from cosim.results.events import CONTACT_LOSS, CONTACT_LOSS_TABLE, ContactLossEvent

    path = tmp_path / "events.h5"
    writer = RunWriter(path, _meta(), flush_interval_s=1e9)
    writer.define_all(layout.bridge_signals())
    writer.define_events(CONTACT_LOSS_TABLE)
    writer.append(0.0, {"bridge/midpoint_uz": 0.0, "bridge/midpoint_ur": 0.0})
    event = ContactLossEvent(vehicle=3, wheel=7, time_s=5.57, run_time_s=5.72, load_n=-1036.0,
                             on_bridge=True)
    writer.append_event(CONTACT_LOSS, event.row())
    real_setitem = h5py.Dataset.__setitem__
    failures = iter([OSError("No space left on device")])

    def full_disk(ds, key, value):
        if ds.name.endswith(CONTACT_LOSS) and next(failures, None) is not None:
            raise OSError("No space left on device")
        real_setitem(ds, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", full_disk)
    with pytest.raises(OSError):
        writer.flush()
    writer.close("failed", error="RuntimeError: the disk filled up")
    with RunFile(path) as run:
        assert run.contact_loss_events() == [event]


def test_a_close_that_cannot_write_leaves_the_run_failed_with_both_errors(tmp_path, monkeypatch):
    """When the last flush itself fails, ``close`` raises its error and still records the
    run as failed, with the run's error and the lost samples named."""
    path = tmp_path / "lost.h5"
    writer = RunWriter(path, _meta(), flush_interval_s=1e9)
    writer.define_all(layout.bridge_signals())
    writer.append(0.0, {"bridge/midpoint_uz": 0.0, "bridge/midpoint_ur": 0.0})
    monkeypatch.setattr(RunWriter, "flush", lambda self: (_ for _ in ()).throw(
        OSError("No space left on device")))
    with pytest.raises(OSError):
        writer.close("failed", error="RuntimeError: step failed")
    monkeypatch.undo()
    with RunFile(path) as run:
        assert run.status == "failed"
        assert run.attr("error") == ("RuntimeError: step failed; the last samples could not be "
                                     "written (OSError: No space left on device)")


def test_metrics_that_cannot_be_computed_leave_the_run_failed(tmp_path):
    """A static wheel load of zero (a vehicle FMU starting with no weight on a wheel) makes
    the offload factor undefined: the run's samples are all in the file, which says failed
    and why, and ``close`` raises (the status used to say completed, with no metrics)."""
    path = tmp_path / "no_weight.h5"
    writer = RunWriter(path, _meta())
    writer.define_all(layout.standard_signals(1))
    writer.define_constant("vehicle_01/P_static", np.zeros(8), "N", "static loads")
    for k in range(3):
        writer.append(k * STEP_S, _step_values(k, 1))
    with pytest.raises(ValueError):
        writer.close()
    with RunFile(path) as run:
        assert run.status == "failed" and run.samples == 3
        assert run.attr("error").startswith("the run completed, but its metrics could not be "
                                            "computed (ValueError")


def test_reader_refuses_files_that_are_not_run_files(tmp_path):
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f["x"] = [1, 2]
    with pytest.raises(RunFileError, match="not a cosim run file"):
        RunFile(plain)
    from cosim.master.hdf5_recorder import FORMAT as SIMULATE_FORMAT

    simulated = tmp_path / "simulated.h5"
    with h5py.File(simulated, "w") as f:  # the format attribute `cosim simulate` writes
        f.attrs["format"] = SIMULATE_FORMAT
    with pytest.raises(RunFileError, match=r"results file of `cosim simulate`.*read_results"):
        RunFile(simulated)
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    with pytest.raises(RunFileError, match="not an HDF5 file"):
        RunFile(text)
    with pytest.raises(RunFileError, match="no such file"):
        RunFile(tmp_path / "missing.h5")


def test_the_writer_replaces_run_files_only(tmp_path):
    """A scenario, a text file, another HDF5 file or a folder given as the output is
    refused and left as it was (``cosim run s.toml -o s.toml`` had replaced the scenario
    by a run file); an earlier run file, an empty file and an HDF5 file that does not open
    (what a run killed while writing leaves) are replaced; a file that cannot be created
    is a RunFileError naming it."""
    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=0.01)
    scenario = tmp_path / "s.toml"
    scenario.write_text("[scenario]\n")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = [1, 2]
    for path in (scenario, other, tmp_path):
        before = path.read_bytes() if path.is_file() else None
        with pytest.raises(RunFileError, match=r"not overwritten|is a folder"):
            RunWriter(path, meta)
        assert before is None or path.read_bytes() == before
    earlier = tmp_path / "earlier.h5"
    with RunWriter(earlier, meta):
        pass
    empty = tmp_path / "empty.h5"
    empty.touch()
    torn = tmp_path / "torn.h5"
    torn.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 40)
    for path in (earlier, empty, torn):
        with RunWriter(path, meta):
            pass
        with RunFile(path) as run:
            assert run.status == "completed"
    with pytest.raises(RunFileError, match="cannot be created"):
        RunWriter(tmp_path / "s.toml" / "run.h5", meta)


def test_a_completed_run_is_kept_until_its_replacement_completes(tmp_path, caplog):
    """A run that fails (at start-up or later) or dies leaves the completed run it was to
    replace at previous_run_path, readable; a run that completes removes it. Before, a
    failed start-up had replaced a completed run file with an empty failed one."""
    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=0.01)
    path = _write(tmp_path / "coupled.h5", n_steps=5)
    kept = previous_run_path(path)
    assert kept == tmp_path / "coupled.previous.h5"
    with pytest.raises(RuntimeError, match="FMU failed"):
        with RunWriter(path, meta):
            raise RuntimeError("FMU failed to instantiate")
    with RunFile(path) as run:
        assert run.status == "failed"
    with RunFile(kept) as run:
        assert run.status == "completed" and run.time.size == 5
    assert "kept as" in caplog.text and kept.name in caplog.text
    # a failed run is replaced without keeping it; the completed one stays aside
    with pytest.raises(RuntimeError):
        with RunWriter(path, meta):
            raise RuntimeError("again")
    with RunFile(kept) as run:
        assert run.time.size == 5
    # a run that dies (the writer never closed) leaves the completed run aside
    _write(tmp_path / "other.h5", n_steps=3)
    RunWriter(tmp_path / "other.h5", meta)
    with RunFile(tmp_path / "other.previous.h5") as run:
        assert run.status == "completed" and run.time.size == 3
    # a completed replacement removes it
    _write(path, n_steps=4)
    assert not kept.exists()
    with RunFile(path) as run:
        assert run.time.size == 4


def test_a_truncated_run_file_is_a_clear_error_at_once(tmp_path):
    """A run file cut short (a partial copy, a full disk) is refused when opened, naming the
    truncation. It had opened as a SWMR reader, whose reads of /time then retried for good
    (``cosim plot`` hung) or raised HDF5's RuntimeError (``cosim summary``)."""
    import time

    whole = _write(tmp_path / "run.h5", n_steps=3000)
    cut = tmp_path / "cut.h5"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    started = time.monotonic()
    with pytest.raises(RunFileError, match=r"is truncated.*partial copy or a full disk"):
        RunFile(cut)
    assert time.monotonic() - started < 10
    assert samples_written(cut) is None


def test_a_file_caught_short_while_written_is_read_on_another_try(tmp_path, monkeypatch):
    """A file a writer extends can be caught shorter than its superblock says for a moment;
    the reader tries again and reads it (it had been refused as truncated, a running run
    now and then unreadable by `cosim summary`)."""
    import cosim.results.reader as reader

    path = _write(tmp_path / "run.h5", n_steps=20)
    real, calls = reader.h5py.File, []

    def caught_short(*args, **kwargs):
        calls.append(args)
        if len(calls) == 1:
            raise OSError("Unable to synchronously open file (truncated file: eof = 1)")
        return real(*args, **kwargs)

    monkeypatch.setattr(reader.h5py, "File", caught_short)
    with RunFile(path) as run:
        assert run.samples == 20
    assert len(calls) == 2


def test_reader_refuses_unknown_layout_version(tmp_path):
    path = _write(tmp_path / "run.h5", n_steps=3)
    with h5py.File(path, "r+") as f:
        f.attrs["layout_version"] = 2
    with pytest.raises(RunFileError, match="layout version 2 is not supported"):
        RunFile(path)


_PEEK = """
import sys, h5py
with h5py.File(sys.argv[1], "r", swmr=True) as f:
    print(f["time"].shape[0], f.attrs["status"])
"""


def _rows_on_disk(path) -> tuple[int, str]:
    """Rows of /time and status as another process sees them (SWMR read)."""
    out = subprocess.run(
        [sys.executable, "-c", _PEEK, str(path)], capture_output=True, text=True, check=True
    ).stdout.split()
    return int(out[0]), out[1]


def test_samples_reach_the_file_once_the_flush_interval_has_passed(tmp_path):
    """With a fake clock: samples stay buffered before the interval and are on disk, readable
    by another process while the run goes, right after it."""
    now = [0.0]
    path = tmp_path / "run.h5"
    writer = RunWriter(path, _meta(), flush_interval_s=1.0, clock=lambda: now[0])
    writer.define_all(layout.bridge_signals())
    for k in range(3):
        now[0] = 0.3 * k
        writer.append(k * STEP_S, {"bridge/midpoint_uz": k, "bridge/midpoint_ur": k})
    assert _rows_on_disk(path) == (0, "running")
    now[0] = 1.0
    writer.append(3 * STEP_S, {"bridge/midpoint_uz": 3, "bridge/midpoint_ur": 3})
    assert _rows_on_disk(path) == (4, "running")
    writer.close()
    assert _rows_on_disk(path) == (4, "completed")


def test_signal_descriptions_name_the_frames_the_values_are_in():
    """The car-body lateral acceleration is the vehicle FMU's floor[p].ay, y_T of the canted
    track frame T (``vehicle_fmu.outputs.floor_acceleration``), as docs/results.md says; the
    coupling rows hold the macro step ending at the sample."""
    specs = {spec.key: spec for spec in layout.vehicle_signals(1) + layout.coupling_signals()}
    ay = specs["vehicle_01/carbody_ay"].description
    assert "canted track frame T" in ay and "frame H" not in ay
    assert "0 at the initial sample" in specs["coupling/iterations"].description


def test_metrics_that_cannot_be_stored_leave_the_run_failed(tmp_path):
    """Metrics given to ``close`` that are not plain values (a set): the file says failed and
    why, with no metrics, and ``close`` raises (the status used to be written first, as
    completed)."""
    path = tmp_path / "bad_metrics.h5"
    writer = RunWriter(path, _meta())
    writer.define_all(layout.bridge_signals())
    writer.append(0.0, {"bridge/midpoint_uz": 0.0, "bridge/midpoint_ur": 0.0})
    with pytest.raises(TypeError):
        writer.close(metrics={"peaks": {1, 2}})
    with RunFile(path) as run:
        assert run.status == "failed" and run.metrics() is None
        assert run.attr("error").startswith("the run completed, but its metrics could not be "
                                            "stored (TypeError")
