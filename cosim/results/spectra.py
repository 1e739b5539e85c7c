"""Fourier amplitude spectra of response histories and their peak frequencies.

Choices (documented in ``docs/results.md``): the history is detrended first (``"constant"``
removes the mean, so that a deck vibrating about its train-deflected shape shows its
vibration and not the offset; ``"linear"`` also removes a linear drift; ``None`` keeps
everything), optionally tapered by a window whose coherent gain is divided out (so a
sinusoid's amplitude is kept), and zero-padded to ``pad_factor`` times its length, which
samples the spectrum ``pad_factor`` times more finely than 1/T without changing it.
The amplitude is the continuous Fourier transform's modulus approximated by
``dt·|FFT(x)|``: a sinusoid of amplitude A lasting T seconds peaks at A·T/2. Peak
frequencies are searched above ``f_min_hz``, leaving out the quasi-static deflection under
the passing train (a transit lasts 6–10 s, i.e. below about 0.3 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft

DEFAULT_F_MIN_HZ = 0.5
"""Lowest frequency [Hz] of the peak search (above the quasi-static train passage)."""


@dataclass(frozen=True)
class Spectrum:
    """One-sided Fourier amplitude spectrum.

    Attributes
    ----------
    frequency_hz
        Frequencies [Hz], shape (m,).
    amplitude
        ``dt·|FFT(x)|`` in [unit of x · s], shape (m,).
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray

    def peak(
        self, f_min_hz: float = DEFAULT_F_MIN_HZ, f_max_hz: float | None = None
    ) -> tuple[float, float]:
        """Frequency [Hz] and amplitude of the largest amplitude in [f_min_hz, f_max_hz]."""
        band = self.frequency_hz >= f_min_hz
        if f_max_hz is not None:
            band &= self.frequency_hz <= f_max_hz
        if not band.any():
            return float("nan"), float("nan")
        index = np.flatnonzero(band)[np.argmax(self.amplitude[band])]
        return float(self.frequency_hz[index]), float(self.amplitude[index])


def amplitude_spectrum(
    x: np.ndarray,
    dt_s: float,
    detrend: str | None = "constant",
    window: str | None = None,
    pad_factor: int = 4,
) -> Spectrum:
    """Fourier amplitude spectrum of a uniformly sampled history.

    Parameters
    ----------
    x
        Samples, shape (n,), n ≥ 2.
    dt_s
        Sampling interval [s].
    detrend
        ``"constant"``, ``"linear"`` or ``None`` (``scipy.signal.detrend``).
    window
        Any ``scipy.signal.get_window`` name (``"hann"``, ``"tukey"``...), or ``None``.
    pad_factor
        Zero-padding factor ≥ 1 of the transform length.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"a spectrum needs a history of shape (n >= 2,), not {x.shape}")
    if not dt_s > 0:
        raise ValueError(f"dt_s must be positive, not {dt_s}")
    if pad_factor < 1:
        raise ValueError(f"pad_factor must be at least 1, not {pad_factor}")
    from scipy import signal  # on first use: slow to import (about 1 s)

    if detrend is not None:
        x = signal.detrend(x, type=detrend)
    if window is not None:
        taper = signal.get_window(window, x.size, fftbins=False)
        x = x * taper / taper.mean()
    n_fft = fft.next_fast_len(pad_factor * x.size, real=True)
    amplitude = np.abs(fft.rfft(x, n_fft)) * dt_s
    return Spectrum(fft.rfftfreq(n_fft, dt_s), amplitude)


def uniform_step(time_s: np.ndarray) -> float:
    """The sampling interval [s] of a uniform time grid (raises ValueError otherwise)."""
    steps = np.diff(np.asarray(time_s, dtype=float))
    if steps.size == 0:
        raise ValueError("a time grid needs at least two samples")
    dt = float(np.median(steps))
    if not np.allclose(steps, dt, rtol=1e-6, atol=1e-9 * max(1.0, abs(dt))):
        raise ValueError("the time grid is not uniform")
    return dt
