"""Summary figures: the curves drawn are the completed cases, grouped and sorted."""

from __future__ import annotations

import numpy as np

from cosim.batch.plotting import plot_summary, summary_curves
from cosim.batch.record import COMPLETED, FAILED, CaseRecord
from cosim.batch.summary import read_summary, write_summary

KEYS = ["train.speed_kmh", "earthquake.start_s"]


def _passage_s(speed_kmh: float) -> float:
    """Train passage over the paper bridge: (207 + 9·25 + 20.5) m at the speed."""
    return 452.5 / (speed_kmh / 3.6)


def _summary(tmp_path):
    records = []
    for speed in (160.0, 80.0, 120.0):
        for start in (0.54, 3.11):
            status = FAILED if (speed, start) == (120.0, 3.11) else COMPLETED
            metrics = ({"train_on_bridge_s": _passage_s(speed), "where": "deck"}
                       if status == COMPLETED else {})
            records.append(CaseRecord(f"c{speed:g}-{start:g}", {KEYS[0]: speed, KEYS[1]: start},
                                      status, metrics=metrics))
    return write_summary(tmp_path, records, KEYS, {"sweep": "s"})[1]


def test_curves_hold_completed_cases_per_other_parameter_sorted(tmp_path):
    table = read_summary(_summary(tmp_path))
    curves = summary_curves(table, "train_on_bridge_s", KEYS[0])
    assert sorted(curves) == ["start_s=0.54", "start_s=3.11"]
    x, y = curves["start_s=0.54"]
    np.testing.assert_array_equal(x, [80.0, 120.0, 160.0])
    np.testing.assert_allclose(y, [_passage_s(v) for v in x], rtol=1e-15)
    x, _ = curves["start_s=3.11"]
    np.testing.assert_array_equal(x, [80.0, 160.0])  # the failed case is left out


def test_one_figure_per_numeric_metric_and_parameter(tmp_path):
    written = plot_summary(_summary(tmp_path), tmp_path / "fig")
    names = sorted(p.name for p in written)
    assert names == ["train_on_bridge_s__vs__earthquake.start_s.png",
                     "train_on_bridge_s__vs__train.speed_kmh.png"]
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_command_draws_a_sweep_summary(tmp_path, capsys):
    """`cosim plot summary.h5` recognises a sweep summary and writes the same figures."""
    from cosim.cli import main

    assert main(["plot", str(_summary(tmp_path)), "-o", str(tmp_path / "cli")]) == 0
    printed = capsys.readouterr().out.split()
    assert sorted(p.rsplit("/", 1)[1] for p in printed) == [
        "train_on_bridge_s__vs__earthquake.start_s.png",
        "train_on_bridge_s__vs__train.speed_kmh.png"]


def test_summary_metrics_reads_the_peaks_of_a_run_file(tmp_path):
    """The batch's default metrics function returns the run summary's peak entries."""
    from cosim.results import summary_metrics
    from cosim.results.synthetic import write_synthetic_run

    path = write_synthetic_run(tmp_path / "run.h5")
    metrics = summary_metrics(path)
    assert metrics["status"] == "completed"
    assert metrics["bridge"]["vertical"]["peak_m"] > 0
    assert "vehicles" not in metrics


def test_peak_figures_draw_magnitudes_with_units_and_limits(tmp_path, monkeypatch):
    """Of the run metrics' entries of a peak, only the magnitude is drawn (the signed copy
    and where the peak was, sample index, column, wheel, are not: they had made 47 figures of
    a small sweep, a third of them meaningless), with the unit of its name on the axis and
    its limit as a dashed line; the title counts the cases left out."""
    import matplotlib.pyplot as plt

    from cosim.batch.plotting import axis_label

    records = []
    for speed, status in ((100.0, COMPLETED), (140.0, COMPLETED), (260.0, FAILED)):
        metrics = ({"carbody_vertical.abs": speed / 80, "carbody_vertical.value": -speed / 80,
                    "carbody_vertical.index": 3.0, "carbody_vertical.column": 0.0,
                    "carbody_vertical.limit_mps2": 2.0, "derailment.max": speed / 500,
                    "derailment.wheel": 8.0, "derailment.limit": 0.8,
                    "bridge.vertical.peak_m": 0.01, "bridge.vertical.value_m": -0.01}
                   if status == COMPLETED else {})  # flat, as the case runner stores them
        records.append(CaseRecord(f"c{speed:g}", {KEYS[0]: speed}, status, metrics=metrics))
    summary = write_summary(tmp_path, records, KEYS[:1], {"sweep": "s"})[1]
    drawn = {}
    monkeypatch.setattr(plt.Figure, "savefig",
                        lambda fig, path, **kw: drawn.__setitem__(path.name, fig.axes[0]))
    plot_summary(summary, tmp_path / "fig")
    assert sorted(drawn) == [f"{m}__vs__train.speed_kmh.png" for m in (
        "bridge.vertical.peak_m", "carbody_vertical.abs", "derailment.max")]
    ax = drawn["carbody_vertical.abs__vs__train.speed_kmh.png"]
    assert ax.get_ylabel() == "carbody_vertical.abs [m/s²]"
    assert ax.get_xlabel() == "train.speed_kmh [km/h]"
    (limit,) = [line for line in ax.lines if line.get_label() == "limit 2"]
    assert set(limit.get_ydata()) == {2.0}
    assert "1 of 3 cases not completed, left out" in ax.get_title()
    assert axis_label("bridge.vertical.spectral_peak_amplitude_m_s") == (
        "bridge.vertical.spectral_peak_amplitude_m_s [m·s]")
    assert axis_label("derailment.max") == "derailment.max"
    import h5py

    with h5py.File(summary, "r") as h5:  # the same units as attributes of summary.h5
        assert h5["metrics/carbody_vertical.abs"].attrs["unit"] == "m/s²"
        assert h5["metrics/bridge.vertical.peak_m"].attrs["unit"] == "m"
        assert h5["parameters/train.speed_kmh"].attrs["unit"] == "km/h"
        assert "unit" not in h5["metrics/derailment.max"].attrs
