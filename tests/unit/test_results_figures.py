"""The figures and the report as drawn, on analytic stand-in runs
(:mod:`cosim.results.synthetic`): legends clear of the data, captions naming what is drawn,
fig. 3 as the run's window, records of runs without earthquake left out, panel letters,
limit lines inside the axes, one style per run across figs. 4–6, and the summary table's
spectral peaks, signs and units."""

from __future__ import annotations

import re

import h5py
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from cosim.results import figures
from cosim.results.figures import bridge, ground, style, vehicles
from cosim.results.labels import legend_labels, record_caption
from cosim.results.reader import RunFile
from cosim.results.report import write_report
from cosim.results.summary import run_summary, summary_rows
from cosim.results.synthetic import SyntheticRun, write_synthetic_run

BASE = dict(duration_s=6.0, step_s=0.01)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A two-vehicle train (i)–(iii), and coupled runs with two more start times; the
    vertical deck response at 5.6 Hz, close to the right edge of a 6 Hz spectrum. The
    train-only run's record is ``none``, as in a real run without earthquake."""
    folder = tmp_path_factory.mktemp("figure_runs")
    freq = (5.6, 1.57)
    specs = {
        "coupled": SyntheticRun(case="coupled", n_vehicles=2, seismic_frequency_hz=freq, **BASE),
        "train": SyntheticRun(case="train-only", n_vehicles=2, **BASE),
        "ec8": SyntheticRun(case="ec8-mass", seismic_frequency_hz=(5.4, 1.55), **BASE),
        "eq054": SyntheticRun(
            case="coupled", n_vehicles=2, earthquake_start_s=0.54, seismic_frequency_hz=freq,
            **BASE,
        ),
        "eq150": SyntheticRun(
            case="coupled", n_vehicles=2, earthquake_start_s=1.5, seismic_frequency_hz=freq,
            **BASE,
        ),
        "short": SyntheticRun(case="coupled", n_vehicles=2, duration_s=3.0, step_s=0.01),
        "long": SyntheticRun(case="coupled", n_vehicles=6, duration_s=20.0, step_s=0.01),
    }
    paths = {name: write_synthetic_run(folder / f"{name}.h5", spec) for name, spec in specs.items()}
    with h5py.File(paths["train"], "r+") as f:  # as a real run without earthquake has it
        f.attrs["record_label"], f.attrs["record_synthetic"] = "none", False
    return paths


@pytest.fixture
def opened(files):
    """Open run files by name; closed after the test."""
    runs: list[RunFile] = []

    def open_(*names: str) -> list[RunFile]:
        out = [RunFile(files[n]) for n in names]
        runs.extend(out)
        return out

    yield open_
    for run in runs:
        run.close()


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plotting functions would save, by file name, drawn (not written)."""
    figs: dict[str, Figure] = {}

    def save(fig, path):
        fig.draw_without_rendering()
        figs[path.name] = fig
        return path

    monkeypatch.setattr(style, "save", save)
    return figs


def _display_points(line, steps: int = 20) -> np.ndarray:
    """The line's finite points in display coordinates, each segment sampled ``steps`` times
    (a legend can hide a segment between two vertices)."""
    xy = np.column_stack(line.get_data()).astype(float)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    pts = line.axes.transData.transform(xy)
    if len(pts) < 2:
        return pts
    s = np.linspace(0.0, 1.0, steps, endpoint=False)
    dense = pts[:-1, None, :] + (pts[1:] - pts[:-1])[:, None, :] * s[None, :, None]
    return np.vstack([dense.reshape(-1, 2), pts[-1:]])


def test_fig4_spectrum_legends_cover_no_data(opened, drawn, tmp_path):
    """The legend boxes of panels (b) and (d) hold none of the plotted spectra's points in
    display coordinates, also when the peaks lie at the right edge (5.6 Hz of 6 Hz)."""
    runs = opened("coupled", "train", "ec8")
    bridge.plot_bridge_cases(runs, tmp_path / "fig4.png", f_max_hz=6.0)
    fig = drawn["fig4.png"]
    spectra = [ax for ax in fig.axes if "Fourier spectrum" in ax.get_title(loc="left")]
    assert len(spectra) == 2
    for ax in spectra:
        legend = ax.get_legend()
        assert legend is not None
        box = legend.get_window_extent()
        for line in ax.lines:
            pts = _display_points(line)
            inside = (
                (pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1)
                & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1)
            )
            assert not inside.any(), f"legend of {ax.get_title(loc='left')!r} covers data"


def test_report_fig6_caption_names_the_vehicles_drawn(files, tmp_path):
    """A two-vehicle train: fig. 6 draws vehicles 1 and 2, and the caption says so."""
    page = write_report([files["coupled"], files["train"], files["ec8"]], tmp_path).read_text(
        encoding="utf-8"
    )
    caption = re.search(r"fig6_vehicles\.png: ([^<]*)</figcaption>", page).group(1)
    assert "vehicles 1 and 2" in caption
    assert "fifth vehicles" not in caption


def test_fig6_caption_of_a_long_train_names_vehicles_1_and_5(opened):
    assert "vehicles 1 and 5" in figures.figure_captions(opened("long"))["fig6"]


def test_report_fig3_caption_and_record_line(files, tmp_path):
    """Fig. 3's caption gives the run window and the resolution; the record line leaves
    out the train-only run (no "; none")."""
    page = write_report([files["short"], files["train"]], tmp_path).read_text(encoding="utf-8")
    caption = re.search(r"fig3_ground_motion\.png: ([^<]*)</figcaption>", page).group(1)
    assert "run window τ = 0.00 to 3.00 s" in caption and "not the whole record" in caption
    assert "Δf = 0.33 Hz" in caption
    assert "none" not in re.search(r"<p>(Record: [^<]*)</p>", page).group(1)


def test_fig3_of_a_short_window_says_so_and_draws_no_smoothed_copy(opened, drawn, tmp_path):
    """3 s at 0.01 s: bins 0.33 Hz apart, so the 0.2 Hz running mean is one bin. The titles
    say it is the run's window; no 'smoothed' curve (identical to the raw one) is drawn or
    legended; the marked peak is a bin, given with the resolution, to one decimal."""
    (run,) = opened("short")
    ground.plot_ground_motion(run, tmp_path / "fig3.png")
    fig = drawn["fig3.png"]
    assert "run window τ = 0.00 to 3.00 s" in fig.get_suptitle()
    assert "not the whole record" in fig.get_suptitle()
    histories, spectra = fig.axes[0::2], fig.axes[1::2]
    for ax in histories:
        assert "peak in the window" in ax.get_title(loc="left")
    for ax in spectra:
        labels = ax.get_legend_handles_labels()[1]
        assert not any(label.startswith("smoothed") for label in labels), labels
        assert len([line for line in ax.lines if line.get_label() != "_nolegend_"]) == 2
        (peak,) = [label for label in labels if label.startswith("peak")]
        assert re.fullmatch(r"peak \d+\.\d Hz \(largest bin, Δf = 0\.33 Hz\)", peak), peak


def test_fig3_of_a_long_window_keeps_the_smoothed_spectrum(opened, drawn, tmp_path):
    """20 s: bins 0.05 Hz apart, the running mean spans four, so raw and smoothed are drawn
    and the smoothed peak is marked with Δf = 0.05 Hz."""
    (run,) = opened("long")
    ground.plot_ground_motion(run, tmp_path / "fig3.png")
    labels = drawn["fig3.png"].axes[1].get_legend_handles_labels()[1]
    assert labels[0] == "raw" and labels[1].startswith("smoothed")
    assert labels[2].startswith("peak") and "(smoothed, Δf = 0.05 Hz)" in labels[2]


def test_record_caption_leaves_out_runs_without_earthquake(opened):
    coupled, train = opened("coupled", "train")
    assert record_caption([coupled, train]) == f"Record: {coupled.record_label}"
    assert "none" not in record_caption([train, coupled])
    assert record_caption([train]) == "Record: none (no earthquake)"


def test_fig6_panels_are_lettered_across_the_rows(opened, drawn, tmp_path):
    """As the paper's caption: (a) vehicle 1 vertical, (b) the second vehicle's vertical,
    (c) vehicle 1 lateral, ..., (h) the second vehicle's ΔP/P, then (i)/(j) the wheelsets'
    lateral positions."""
    runs = opened("coupled")
    vehicles.plot_vehicle_response(runs, tmp_path / "fig6.png")
    fig = drawn["fig6.png"]
    titles = [ax.get_title(loc="left") for ax in fig.axes]  # row by row
    assert [t[:3] for t in titles] == [f"({c})" for c in "abcdefghij"]
    assert titles[0] == "(a) vehicle 1" and titles[1] == "(b) vehicle 2"
    assert titles[2] == "(c) vehicle 1"
    assert fig.axes[0].get_ylabel().startswith("vertical")
    assert fig.axes[2].get_ylabel().startswith("lateral")
    assert fig.axes[8].get_ylabel() == "wheelset |dy| [mm]"
    drawn_dy = fig.axes[8].get_lines()[0].get_ydata()
    assert np.nanmax(drawn_dy) > 30.0  # the synthetic run's wheelsets: 30 mm and more


def test_fig6_without_wheelset_positions_keeps_the_time_axis(drawn, tmp_path):
    """A run without wheelset positions (a vehicle FMU without ``wheelset[w].dy``: all NaN)
    leaves the fifth row empty, saying so, on the time axis of the rows above."""
    path = write_synthetic_run(tmp_path / "run.h5",
                               SyntheticRun(case="coupled", n_vehicles=2, **BASE))
    with h5py.File(path, "r+") as f:
        for group in ("vehicle_01", "vehicle_02"):
            f[f"signals/{group}/wheelset_dy"][...] = np.nan
    with RunFile(path) as run:
        vehicles.plot_vehicle_response([run], tmp_path / "fig6.png")
    fig = drawn["fig6.png"]
    top, bottom = fig.axes[0], fig.axes[8]
    assert bottom.get_xlim() == pytest.approx(top.get_xlim())
    assert "no wheelset positions in these runs" in [t.get_text() for t in bottom.texts]


def test_limit_lines_lie_inside_the_axes_with_a_margin():
    """Data from -1.8 to 2.26 and limits ±2: the -2 line, just beyond the data, would sit on
    the frame with the automatic margins; it is inside by at least 1 % of the span."""
    fig = Figure()
    ax = fig.subplots()
    t = np.linspace(0.0, 1.0, 101)
    ax.plot(t, np.interp(t, [0.0, 0.5, 1.0], [-1.8, 2.26, 0.0]))
    style.limit_lines(ax, (2.0, -2.0), "limit")
    fig.draw_without_rendering()
    low, high = ax.get_ylim()
    span = high - low
    assert low < -2.0 - 0.01 * span and high > 2.0 + 0.01 * span
    assert ax.get_xlim() == pytest.approx((-0.05, 1.05))  # x untouched


def test_fig6_limit_lines_are_inside_every_panel(opened, drawn, tmp_path):
    runs = opened("coupled", "eq054", "eq150")
    vehicles.plot_vehicle_response(runs, tmp_path / "fig6.png")
    for ax in drawn["fig6.png"].axes:
        low, high = ax.get_ylim()
        limits = [line.get_ydata()[0] for line in ax.lines
                  if line.get_color() in ("tab:red", "0.4")]  # limits; the flange clearance
        assert limits
        for value in limits:
            assert low < value < high
            assert min(value - low, high - value) > 0.01 * (high - low)


def _line_style(line) -> tuple:
    return to_rgba(line.get_color()), line.get_linestyle()


def test_a_run_has_one_style_in_figs_4_5_and_6(opened, drawn, tmp_path):
    """Case (i) and three coupled start times: each coupled run has the same colour and
    line style in figs. 4, 5 and 6; fig. 4 keeps the paper's case styles for the first run
    of each case, and no other run takes case (i)'s blue."""
    runs = opened("coupled", "train", "eq054", "eq150")
    figures.plot_runs(runs, tmp_path)
    by_run: dict[str, set] = {}
    for name in ("fig4_bridge_cases.png", "fig5_timing_study.png"):
        ax = drawn[name].axes[0]  # midpoint vertical displacement
        for run in runs:
            expected = run.signal("bridge/midpoint_uz") * 1e3
            matched = [
                line for line in ax.lines
                if len(line.get_ydata()) == len(expected)
                and np.allclose(line.get_ydata(), expected)
            ]
            if matched:
                by_run.setdefault(run.path.name, set()).add(_line_style(matched[0]))
    coupled = [r for r in runs if r.case == "coupled"]
    ax6 = drawn["fig6_vehicles.png"].axes[0]
    for run, label in zip(coupled, legend_labels(coupled), strict=True):
        (line,) = [ln for ln in ax6.lines if ln.get_label() == label]
        by_run[run.path.name].add(_line_style(line))
    for name, styles in by_run.items():
        assert len(styles) == 1, f"{name} is drawn in {styles}"
    (coupled_style,) = by_run["coupled.h5"]
    (train_style,) = by_run["train.h5"]
    assert coupled_style == (to_rgba("black"), "-")
    assert train_style == (to_rgba("tab:blue"), "-")
    others = [next(iter(by_run[n])) for n in ("eq054.h5", "eq150.h5")]
    assert len({*others, coupled_style, train_style}) == 4


def test_legend_labels_tell_runs_of_one_case_and_start_apart(files, tmp_path):
    """Two runs of the same case and start are told apart by their file names, and a run
    that did not complete says so with its last instant; they had both read "earthquake at
    τ = 0.00 s", the failed one unmarked."""
    cut = tmp_path / "cut.h5"
    cut.write_bytes(files["eq054"].read_bytes())
    with h5py.File(cut, "r+") as f:
        f.attrs["status"] = "failed"
    with RunFile(files["eq054"]) as a, RunFile(cut) as b, RunFile(files["coupled"]) as c:
        labels = legend_labels([a, b, c])
        end = b.time[-1]
    assert labels[0] == "earthquake at τ = 0.54 s (eq054)"
    assert labels[1] == f"earthquake at τ = 0.54 s (cut) [failed at τ = {end:.2f} s]"
    assert labels[2] == "earthquake at τ = 0.00 s"
    assert len(set(labels)) == 3
    # the same file name in two folders (two studies' runs): the folders tell them apart
    other = tmp_path / "study-b" / "runs"
    other.mkdir(parents=True)
    twin = other / files["eq054"].name
    twin.write_bytes(files["eq054"].read_bytes())
    with RunFile(files["eq054"]) as a, RunFile(twin) as b:
        labels = legend_labels([a, b])
    assert labels[0] == f"earthquake at τ = 0.54 s ({files['eq054'].parent.name}/eq054)"
    assert labels[1] == "earthquake at τ = 0.54 s (runs/eq054)"


def test_summary_gives_no_spectral_peak_without_earthquake(opened):
    """Case (i): no spectral peak (the first bin above the search limit), as fig. 4 draws no
    spectrum for it; a run under the earthquake keeps its peak in Hz."""
    train, coupled = opened("train", "coupled")
    rows = dict(summary_rows(run_summary(train)))
    for direction in ("vertical", "radial"):
        text = rows[f"bridge midpoint {direction} peak"]
        assert "spectral peak – (no earthquake)" in text and "Hz" not in text
    rows = dict(summary_rows(run_summary(coupled)))
    assert re.search(r"spectral peak \d\.\d+ Hz", rows["bridge midpoint vertical peak"])


def test_summary_rows_give_signed_peaks_with_units(opened):
    """Bridge and car-body peaks as the signed values docs/results.md promises; the
    per-vehicle accelerations carry m/s²."""
    (run,) = opened("coupled")
    summary = run_summary(run)
    rows = dict(summary_rows(summary))
    vertical = summary["bridge"]["vertical"]
    assert rows["bridge midpoint vertical peak"].startswith(f"{vertical['value_m']:+.4g} m")
    assert "mean" in rows["bridge midpoint vertical peak"]
    lateral = summary["carbody_lateral"]
    assert rows["car-body lateral acceleration peak"].startswith(f"{lateral['value']:+.3g} m/s²")
    for group in ("vehicle_01", "vehicle_02"):
        text = rows[f"{group} peaks"]
        assert re.fullmatch(
            r"az [+-]\S+ m/s², ay [+-]\S+ m/s², Q/P \S+, ΔP/P \S+", text
        ), text
        peaks = summary["vehicles"][group]["carbody_vertical"]
        assert abs(peaks["value"]) == pytest.approx(peaks["max"])
