"""`cosim summary`, `plot`, `report` and `compare` on analytic stand-in runs."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from matplotlib import image

from cosim.cli import main
from cosim.results.synthetic import SyntheticRun, write_synthetic_run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Cases (i)–(iii) and two more earthquake start times, short and coarse to stay fast."""
    folder = tmp_path_factory.mktemp("runs")
    base = dict(n_vehicles=5, duration_s=10.0, step_s=0.01)
    specs = {
        "case1": SyntheticRun(case="train-only", **base),
        "case2": SyntheticRun(case="ec8-mass", seismic_frequency_hz=(3.0, 1.48), **base),
        "case3": SyntheticRun(case="coupled", earthquake_start_s=0.54, **base),
        "late": SyntheticRun(case="coupled", earthquake_start_s=3.11, **base),
        "later": SyntheticRun(
            case="coupled", earthquake_start_s=5.67, step_s=0.005, n_vehicles=5, duration_s=10.0
        ),
    }
    return {name: write_synthetic_run(folder / f"{name}.h5", spec) for name, spec in specs.items()}


def test_summary_json_matches_an_independent_reading_of_the_file(runs, capsys):
    """Max Q/P and max ΔP/P over wheels on the bridge, recomputed with h5py and NumPy."""
    assert main(["summary", str(runs["case3"]), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    best_qp, best_dp = (0.0, None), (0.0, None)
    with h5py.File(runs["case3"], "r") as f:
        t = f["time"][...]
        for g in sorted(k for k in f["signals"] if k.startswith("vehicle_")):
            P, Q = f[f"signals/{g}/P"][...], f[f"signals/{g}/Q"][...]
            on = f[f"signals/{g}/on_bridge"][...]
            p_static = f[f"signals/{g}/P_static"][...]
            qp = np.where(on, np.abs(Q) / P, -np.inf)
            dp = np.where(on, 1.0 - P / p_static, -np.inf)
            for value, table, best in ((qp.max(), qp, "qp"), (dp.max(), dp, "dp")):
                i, k = np.unravel_index(np.argmax(table), table.shape)
                entry = (value, (g, k + 1, t[i]))
                if best == "qp" and value > best_qp[0]:
                    best_qp = entry
                if best == "dp" and value > best_dp[0]:
                    best_dp = entry
        uz = f["signals/bridge/midpoint_uz"][...]
    for key, (value, (group, wheel, when)) in (("derailment", best_qp), ("offload", best_dp)):
        assert summary[key]["max"] == pytest.approx(value, rel=1e-12)
        assert (summary[key]["vehicle"], summary[key]["wheel"]) == (group, wheel)
        assert summary[key]["time_s"] == pytest.approx(when)
    assert summary["bridge"]["vertical"]["peak_m"] == pytest.approx(np.abs(uz).max())
    assert summary["status"] == "completed" and "synthetic" in summary["record_label"]
    assert summary["macro_steps"] == 1000 and summary["coupling"]["max_iterations"] == 4


def test_summary_text_names_the_record_and_the_peaks(runs, capsys):
    assert main(["summary", str(runs["late"])]) == 0
    text = capsys.readouterr().out
    for expected in (
        "record",
        "synthetic",
        "max Q/P",
        "max ΔP/P",
        "wheel",
        "coupling iterations",
        "bridge midpoint radial peak",
        "wall time",
    ):
        assert expected in text


def test_plot_writes_the_four_figures(runs, tmp_path, capsys):
    """Five runs give figs. 3–6; each PNG is a non-blank image of a readable size."""
    paths = [str(p) for p in runs.values()]
    assert main(["plot", *paths, "-o", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == [
        "fig3_ground_motion.png",
        "fig4_bridge_cases.png",
        "fig5_timing_study.png",
        "fig6_vehicles.png",
    ]
    for name in names:
        pixels = image.imread(tmp_path / name)
        assert pixels.shape[0] > 600 and pixels.shape[1] > 1000
        assert pixels[..., :3].std() > 0.05


def test_a_single_run_gives_no_timing_study(runs, tmp_path):
    assert main(["plot", str(runs["case1"]), "-o", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "fig4_bridge_cases.png",
        "fig6_vehicles.png",
    ]


def test_report_gathers_figures_and_summary_table(runs, tmp_path, capsys):
    paths = [str(runs[n]) for n in ("case1", "case2", "case3")]
    assert main(["report", *paths, "-o", str(tmp_path)]) == 0
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    for png in tmp_path.glob("*.png"):
        assert f'src="{png.name}"' in page
    assert "SYNTHETIC" in page and "max Q/P" in page
    assert "(ii) bridge + 0.3·Qk mass" in page
    assert "http" not in page  # no external assets


def test_compare_reports_interpolation_for_different_grids(runs, capsys):
    assert main(["compare", str(runs["late"]), str(runs["later"]), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["interpolated"] is True
    assert set(result["signals"]) >= {"bridge/midpoint_uz", "vehicle_05/Q"}
    assert main(["compare", str(runs["late"]), str(runs["late"])]) == 0
    text = capsys.readouterr().out
    assert "same time grid" in text and "0.0000e+00" in text


def test_a_file_that_is_not_a_run_file_is_refused_with_a_message(tmp_path, capsys):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    assert main(["summary", str(other)]) == 2
    assert "not a cosim run file" in capsys.readouterr().err


def test_a_reader_closing_the_pipe_ends_the_command_quietly():
    """``cosim ... | head``: the reader closes the pipe after a few bytes; the command ends
    with status 141 (128 + SIGPIPE) and no traceback (it had ended in BrokenPipeError).
    ``modes -n 300 --json`` writes about 140 kB, more than a pipe holds."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "cosim", "modes", "-n", "300", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.read(10)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert "Traceback" not in err and "BrokenPipeError" not in err
