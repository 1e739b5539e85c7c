"""Fig. 3: ground-acceleration components and their Fourier spectra.

One drawing of the paper's layout, for a run file's ground signals (``cosim plot``,
``cosim report``) and for records (``cosim record --plot``): one row per component, the
history on the left (peak in the panel title, in m/s² and g) and the Fourier amplitude
spectrum on the right, raw and smoothed, the smoothed spectrum's peak marked.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.ground_motion.intensity import fourier_amplitude, smoothed_fourier_amplitude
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


def plot_ground_motion(run: RunFile, path: Path, f_max_hz: float = 15.0) -> Path:
    """Fig. 3 of the run's ground motion (the three components, paper order)."""
    time = run.time
    dt = uniform_step(time)
    components = [PlottedComponent(name, run.signal(key), dt, float(time[0]))
                  for key, name in COMPONENTS]
    return plot_components(components, path, "Ground acceleration and Fourier spectra",
                           record_caption([run]), f_max_hz)


def plot_components(components: Sequence[PlottedComponent], path: str | Path, title: str,
                    detail: str, f_max_hz: float = 15.0) -> Path:
    """Write the figure-3 layout of ``components`` (rows, top to bottom) to a PNG file.

    ``title`` and ``detail`` (the record, which must say SYNTHETIC for a synthetic motion)
    head the figure; the spectra are drawn up to ``f_max_hz`` [Hz], and the marked peak is
    the smoothed spectrum's largest value between :data:`PEAK_FROM_HZ` and ``f_max_hz``, so
    it always lies on the axes drawn. Returns the path.
    """
    fig, axes = style.new_figure(len(components), 2, row_in=2.3)
    letters = iter("abcdefghijklmnopqrstuvwxyz")
    for row, component in enumerate(components):
        acc = np.asarray(component.acceleration_mps2, dtype=float)
        peak = float(np.max(np.abs(acc))) if acc.size else 0.0
        ax = axes[row, 0]
        times = component.start_s + np.arange(acc.size) * component.dt_s
        ax.plot(times, acc, color="black", linewidth=0.6)
        ax.set_ylabel("acceleration [m/s²]")
        style.panel(ax, next(letters), f"{component.name}, peak {peak:.2f} m/s² "
                                       f"({peak / STANDARD_GRAVITY_MPS2:.3f} g)")
        freqs, amplitude = fourier_amplitude(acc, component.dt_s)
        _, smooth = smoothed_fourier_amplitude(acc, component.dt_s)
        band = freqs <= f_max_hz
        ax = axes[row, 1]
        ax.plot(freqs[band], amplitude[band], color="0.6", linewidth=0.5, label="raw")
        ax.plot(freqs[band], smooth[band], color="black", linewidth=1.0, label="smoothed")
        searched = (freqs >= PEAK_FROM_HZ) & band  # the peak is marked on the axes drawn
        if np.any(searched):
            f_peak = float(freqs[searched][np.argmax(smooth[searched])])
            ax.axvline(f_peak, color="tab:blue", linestyle=":", linewidth=1.0,
                       label=f"peak {f_peak:.2f} Hz")
        ax.legend(loc="upper right", fontsize=8)
        ax.set_ylabel("Fourier amplitude [m/s]")
        style.panel(ax, next(letters), f"{component.name}, Fourier spectrum")
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    style.caption(fig, title, detail)
    return style.save(fig, Path(path))
