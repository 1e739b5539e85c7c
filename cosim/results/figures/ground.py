"""Fig. 3: ground-acceleration components and their Fourier spectra.

One drawing of the paper's layout, for a run file's ground signals (``cosim plot``,
``cosim report``) and for records (``cosim record --plot``): one row per component, the
history on the left (peak in the panel title, in m/s² and g) and the Fourier amplitude
spectrum on the right, raw and smoothed, the smoothed spectrum's peak marked with the
frequency resolution Δf = 1/T of the spectrum.

A run file holds only the ground motion of the run's window (a few seconds of the record):
its figure says so in the title and the panel titles, and its peaks are those of the window,
not the record's PGA or predominant frequency (``cosim record --plot`` draws the record).
When the running mean over :data:`~cosim.ground_motion.intensity.SMOOTHING_BAND_HZ` spans
a single bin (a window shorter than 1/band, 5 s), there is no smoothed curve: the raw
spectrum is drawn alone and its largest bin is marked, given to the precision Δf allows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.ground_motion.intensity import (
    SMOOTHING_BAND_HZ,
    fourier_amplitude,
    smoothed_fourier_amplitude,
)
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2
from cosim.results.figures import style
from cosim.results.labels import record_caption
from cosim.results.reader import RunFile
from cosim.results.spectra import uniform_step

COMPONENTS = (("ground/a_up", "U-D"), ("ground/a_north", "N-S"), ("ground/a_east", "E-W"))
"""Panel order of the paper: up–down, north–south, east–west."""

PEAK_FROM_HZ = 0.1
"""The marked spectral peak is the largest of the smoothed spectrum from this [Hz] up to the
plotted limit ``f_max_hz``."""


@dataclass(frozen=True)
class PlottedComponent:
    """One row of the figure: a name, the samples [m/s²], their interval [s] and the time of
    the first sample [s]."""

    name: str
    acceleration_mps2: np.ndarray
    dt_s: float
    start_s: float = 0.0


def has_ground_motion(run: RunFile) -> bool:
    """True when the run holds non-zero ground-acceleration signals."""
    keys = [key for key, _ in COMPONENTS]
    return all(run.has(k) for k in keys) and any(np.any(run.signal(k) != 0) for k in keys)


def window_text(run: RunFile) -> str:
    """``"run window τ = -0.15 to 3.00 s"`` (the span of the run's samples)."""
    time = run.time
    return f"run window τ = {time[0]:.2f} to {time[-1]:.2f} s"


def plot_ground_motion(run: RunFile, path: Path, f_max_hz: float = 15.0) -> Path:
    """Fig. 3 of the ground motion of the run's window (the three components, paper order):
    the titles say it is the window, not the whole record."""
    time = run.time
    dt = uniform_step(time)
    components = [PlottedComponent(name, run.signal(key), dt, float(time[0]))
                  for key, name in COMPONENTS]
    title = (f"Ground acceleration during the {window_text(run)} (not the whole record) "
             "and its Fourier spectra")
    return plot_components(components, path, title, record_caption([run]), f_max_hz,
                           scope="in the window",
                           time_label="time [s] (0: first vehicle enters the bridge)")


def resolution_hz(samples: int, dt_s: float) -> float:
    """Frequency resolution Δf = 1/(n·dt) [Hz] of the spectrum of ``samples`` samples."""
    return 1.0 / (samples * dt_s)


def frequency_text(f_hz: float, df_hz: float) -> str:
    """``f_hz`` to the decimals the resolution ``df_hz`` supports: ``1.6`` for Δf = 0.32 Hz,
    ``3.00`` for Δf = 0.05 Hz."""
    decimals = max(0, math.ceil(-math.log10(df_hz))) if df_hz > 0 else 2
    return f"{f_hz:.{decimals}f}"


def is_smoothed(raw: np.ndarray, smooth: np.ndarray) -> bool:
    """False when the running mean changed nothing but round-off (a band of one bin)."""
    if raw.shape != smooth.shape:
        return True
    scale = float(np.max(np.abs(raw))) if raw.size else 0.0
    return not np.allclose(raw, smooth, rtol=1e-9, atol=1e-12 * scale)


def plot_components(components: Sequence[PlottedComponent], path: str | Path, title: str,
                    detail: str, f_max_hz: float = 15.0, scope: str = "",
                    time_label: str = "time [s]") -> Path:
    """Write the figure-3 layout of ``components`` (rows, top to bottom) to a PNG file.

    ``title`` and ``detail`` (the record, which must say SYNTHETIC for a synthetic motion)
    head the figure; ``scope`` (e.g. ``"in the window"``) qualifies the peaks in the panel
    titles. The spectra are drawn up to ``f_max_hz`` [Hz], and the marked peak is the
    smoothed spectrum's largest value (the raw one's when smoothing spans one bin) between
    :data:`PEAK_FROM_HZ` and ``f_max_hz``, so it always lies on the axes drawn; its label
    gives the resolution Δf. Returns the path.
    """
    fig, axes = style.new_figure(len(components), 2, row_in=2.3)
    letters = iter("abcdefghijklmnopqrstuvwxyz")
    where = f" {scope}" if scope else ""
    for row, component in enumerate(components):
        acc = np.asarray(component.acceleration_mps2, dtype=float)
        peak = float(np.max(np.abs(acc))) if acc.size else 0.0
        ax = axes[row, 0]
        times = component.start_s + np.arange(acc.size) * component.dt_s
        ax.plot(times, acc, color="black", linewidth=0.6)
        ax.set_ylabel("acceleration [m/s²]")
        style.panel(ax, next(letters), f"{component.name}, peak{where} {peak:.2f} m/s² "
                                       f"({peak / STANDARD_GRAVITY_MPS2:.3f} g)")
        freqs, amplitude = fourier_amplitude(acc, component.dt_s)
        _, smooth = smoothed_fourier_amplitude(acc, component.dt_s)
        df = resolution_hz(acc.size, component.dt_s)
        smoothed = is_smoothed(amplitude, smooth)
        band = freqs <= f_max_hz
        ax = axes[row, 1]
        if smoothed:
            ax.plot(freqs[band], amplitude[band], color="0.6", linewidth=0.5, label="raw")
            ax.plot(freqs[band], smooth[band], color="black", linewidth=1.0,
                    label=f"smoothed over {SMOOTHING_BAND_HZ:g} Hz")
            searched_curve, kind = smooth, "smoothed"
        else:
            ax.plot(freqs[band], amplitude[band], color="black", linewidth=0.8,
                    label="raw (Δf too coarse to smooth)")
            searched_curve, kind = amplitude, "largest bin"
        searched = (freqs >= PEAK_FROM_HZ) & band  # the peak is marked on the axes drawn
        if np.any(searched):
            f_peak = float(freqs[searched][np.argmax(searched_curve[searched])])
            ax.axvline(f_peak, color="tab:blue", linestyle=":", linewidth=1.0,
                       label=f"peak {frequency_text(f_peak, df)} Hz "
                             f"({kind}, Δf = {df:.2g} Hz)")
        ax.legend(loc="best", fontsize=8)
        ax.set_ylabel("Fourier amplitude [m/s]")
        style.panel(ax, next(letters), f"{component.name}, Fourier spectrum{where}")
    axes[-1, 0].set_xlabel(time_label)
    axes[-1, 1].set_xlabel("frequency [Hz]")
    style.caption(fig, title, detail)
    return style.save(fig, Path(path))
