"""The layout of the paper's figure 3: acceleration histories and their Fourier spectra.

One row per component (the paper's order: U-D, N-S, E-W), the time history on the left and
the Fourier amplitude spectrum on the right. A synthetic motion is marked SYNTHETIC in the
figure title.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.ground_motion.intensity import fourier_amplitude, smoothed_fourier_amplitude
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2


@dataclass(frozen=True)
class PlottedComponent:
    """One row of the figure: a name, the samples [m/s²] and their interval [s]."""

    name: str
    acceleration_mps2: np.ndarray
    dt_s: float


def plot_ground_motion(
    components: Sequence[PlottedComponent],
    path: str | Path,
    title: str,
    max_frequency_hz: float = 15.0,
) -> Path:
    """Write the figure-3 layout to a PNG file and return its path.

    Parameters
    ----------
    components
        The rows, top to bottom.
    path
        Output file (PNG).
    title
        Figure title; it must carry the SYNTHETIC label for a synthetic motion.
    max_frequency_hz
        Upper limit of the spectrum axes [Hz].
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    rows = len(components)
    fig, axes = plt.subplots(rows, 2, figsize=(11, 2.6 * rows + 0.6), squeeze=False)
    letters = "abcdefghijklmnopqrstuvwxyz"
    for row, component in enumerate(components):
        acc_g = np.asarray(component.acceleration_mps2) / STANDARD_GRAVITY_MPS2
        times = np.arange(acc_g.size) * component.dt_s
        history, spectrum = axes[row]
        history.plot(times, acc_g, lw=0.6, color="k")
        history.set_xlabel("time [s]")
        history.set_ylabel("acceleration [g]")
        history.set_title(f"({letters[2 * row]}) {component.name}", loc="left", fontsize=9)
        freqs, amplitude = fourier_amplitude(component.acceleration_mps2, component.dt_s)
        _, smooth = smoothed_fourier_amplitude(component.acceleration_mps2, component.dt_s)
        band = freqs <= max_frequency_hz
        spectrum.plot(freqs[band], amplitude[band], lw=0.5, color="0.6", label="raw")
        spectrum.plot(freqs[band], smooth[band], lw=1.0, color="k", label="smoothed")
        spectrum.set_xlabel("frequency [Hz]")
        spectrum.set_ylabel("Fourier amplitude [m/s]")
        spectrum.set_title(
            f"({letters[2 * row + 1]}) {component.name}: Fourier spectrum", loc="left", fontsize=9
        )
        spectrum.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
