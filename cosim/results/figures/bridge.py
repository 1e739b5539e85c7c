"""Fig. 4 (bridge midpoint displacements of the analysis cases, with spectra) and fig. 5
(the earthquake-timing study)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.results.figures import style
from cosim.results.labels import (
    earthquake_label,
    has_earthquake,
    legend_labels,
    record_caption,
    run_end_s,
    run_label,
)
from cosim.results.reader import RunFile
from cosim.results.spectra import amplitude_spectrum, uniform_step

DIRECTIONS = (("bridge/midpoint_uz", "vertical"), ("bridge/midpoint_ur", "radial"))

MM_PER_M = 1e3


def has_bridge(run: RunFile) -> bool:
    return all(run.has(key) for key, _ in DIRECTIONS) and run.samples >= 2


def has_spectrum(run: RunFile) -> bool:
    """True when fig. 4 draws the run's spectra and their peaks mean something: runs with an
    earthquake. Without one (case (i)) the deck only deflects quasi-statically under the
    train, and the "peak" above the search limit is the first bin of that leakage tail
    (as in the paper, whose spectra are of cases (ii) and (iii) only)."""
    return has_earthquake(run.case, run.earthquake_start_s, run_end_s(run))


def plot_bridge_cases(
    runs: list[RunFile], path: Path, f_max_hz: float = 8.0, styles: dict | None = None
) -> Path:
    """Fig. 4: midpoint vertical (a) and radial (c) displacement [mm] of each run, one line per
    file labelled by its case, and the Fourier spectra (b, d) of the runs with an earthquake
    (mean removed, see :mod:`cosim.results.spectra`), drawn up to ``f_max_hz``. ``styles``:
    a :func:`style.run_styles` mapping shared with the other figures."""
    fig, axes = style.new_figure(2, 2, row_in=3.0)
    letters = iter("abcd")
    for row, (key, name) in enumerate(DIRECTIONS):
        ax_t, ax_f = axes[row]
        lines = style.styles_for(runs, styles)
        for run, line, label in zip(runs, lines, legend_labels(runs), strict=True):
            history = run.signal(key)
            ax_t.plot(run.time, history * MM_PER_M, linewidth=0.9, label=label, **line)
            if not has_spectrum(run):
                continue
            spectrum = amplitude_spectrum(history * MM_PER_M, uniform_step(run.time))
            f_peak, _ = spectrum.peak()
            band = spectrum.frequency_hz <= f_max_hz
            ax_f.plot(
                spectrum.frequency_hz[band],
                spectrum.amplitude[band],
                linewidth=0.9,
                label=f"peak {f_peak:.2f} Hz",
                **line,
            )
        ax_t.set_ylabel(f"{name} displacement [mm]")
        style.panel(ax_t, next(letters), f"midpoint {name} displacement")
        ax_f.set_ylabel("Fourier amplitude [mm·s]")
        style.panel(ax_f, next(letters), f"midpoint {name} displacement, Fourier spectrum")
        if ax_f.lines:
            ax_f.legend(fontsize=8, loc="best")  # not over the peaks, wherever they are
    axes[-1, 0].set_xlabel("time [s] (0: first vehicle enters the bridge)")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    style.figure_legend(fig, axes[0, 0])
    style.caption(fig, "Bridge midpoint displacement", record_caption(runs))
    return style.save(fig, path)


def timing_runs(runs: list[RunFile]) -> list[RunFile]:
    """Runs of the timing study: coupled runs with an earthquake, by start time."""
    coupled = [r for r in runs if r.case == "coupled" and r.earthquake_start_s is not None]
    return sorted(coupled, key=lambda r: r.earthquake_start_s)


def plot_timing_study(runs: list[RunFile], path: Path, styles: dict | None = None) -> Path:
    """Fig. 5: midpoint vertical (a) and radial (b) displacement [mm] for each earthquake
    start time, with the start times marked. ``styles``: as :func:`plot_bridge_cases`."""
    fig, axes = style.new_figure(2, 1, width_in=10.0, row_in=2.8)
    lines = list(zip(runs, style.styles_for(runs, styles), strict=True))
    for ax, (key, name), letter in zip(axes[:, 0], DIRECTIONS, "ab", strict=True):
        for run, line in lines:
            ax.plot(
                run.time,
                run.signal(key) * MM_PER_M,
                linewidth=0.9,
                label=earthquake_label(run.earthquake_start_s, run_end_s(run)),
                **line,
            )
            ax.axvline(run.earthquake_start_s, linewidth=0.6, alpha=0.5, **line)
        ax.set_ylabel(f"{name} displacement [mm]")
        style.panel(ax, letter, f"midpoint {name} displacement")
    axes[-1, 0].set_xlabel("time [s] (0: first vehicle enters the bridge; thin lines: starts)")
    style.figure_legend(fig, axes[0, 0], columns=len(runs))
    style.caption(
        fig,
        "Bridge midpoint displacement for different earthquake start times",
        record_caption(runs),
    )
    return style.save(fig, path)


def peak_table(runs: list[RunFile]) -> list[tuple[str, float, float]]:
    """(label, vertical peak, radial peak) [m] of each run, for the report."""
    rows = []
    for run in runs:
        peaks = [float(np.max(np.abs(run.signal(key)))) for key, _ in DIRECTIONS]
        rows.append((run_label(run, with_start=True), peaks[0], peaks[1]))
    return rows
