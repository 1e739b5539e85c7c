"""Fig. 3: the three ground-acceleration components and their Fourier spectra."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.results.figures import style
from cosim.results.labels import record_caption
from cosim.results.reader import RunFile
from cosim.results.spectra import amplitude_spectrum, uniform_step

COMPONENTS = (("ground/a_up", "U-D"), ("ground/a_north", "N-S"), ("ground/a_east", "E-W"))
"""Panel order of the paper: up–down, north–south, east–west."""


def has_ground_motion(run: RunFile) -> bool:
    """True when the run holds non-zero ground-acceleration signals."""
    keys = [key for key, _ in COMPONENTS]
    return all(run.has(k) for k in keys) and any(np.any(run.signal(k) != 0) for k in keys)


def plot_ground_motion(run: RunFile, path: Path, f_max_hz: float = 15.0) -> Path:
    """Fig. 3 of the run's ground motion: histories (a, c, e) and spectra (b, d, f) [m/s², m/s]."""
    fig, axes = style.new_figure(3, 2, row_in=2.3)
    time = run.time
    dt = uniform_step(time)
    letters = iter("abcdef")
    for row, (key, name) in enumerate(COMPONENTS):
        acc = run.signal(key)
        ax = axes[row, 0]
        ax.plot(time, acc, color="black", linewidth=0.6)
        ax.set_ylabel("acceleration [m/s²]")
        style.panel(ax, next(letters), f"{name}, peak {np.max(np.abs(acc)):.2f} m/s²")
        spectrum = amplitude_spectrum(acc, dt, detrend=None, pad_factor=1)
        band = spectrum.frequency_hz <= f_max_hz
        ax = axes[row, 1]
        ax.plot(spectrum.frequency_hz[band], spectrum.amplitude[band], color="black", lw=0.6)
        f_peak, _ = spectrum.peak(f_min_hz=0.1)
        ax.axvline(
            f_peak, color="tab:blue", linestyle=":", linewidth=1.0, label=f"peak {f_peak:.2f} Hz"
        )
        ax.legend(loc="upper right", fontsize=8)
        ax.set_ylabel("Fourier amplitude [m/s]")
        style.panel(ax, next(letters), f"{name}, Fourier spectrum")
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    style.caption(fig, "Ground acceleration and Fourier spectra", record_caption([run]))
    return style.save(fig, path)
