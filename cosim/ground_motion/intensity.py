"""Intensity measures of one acceleration component.

All take the samples of one component at t_k = k·dt [m/s²], shape (n,), and return SI values.

* PGA: the sample of largest magnitude, with its sign and time.
* PGV: the largest |v| of the velocity integrated with the trapezoidal rule, after a
  baseline correction (mean of the acceleration removed by default).
* Arias intensity I_A = π/(2g)·∫a² dt [m/s] and the 5–95 % significant duration
  (Trifunac & Brady 1975): the time between 5 % and 95 % of I_A on the Husid curve.
* Fourier amplitude spectrum |A(f)| = dt·|Σ a_k e^{−2πi f k dt}| [m/s] and its peak, after
  smoothing with a running mean over a fixed band (0.2 Hz by default).
* Mean period T_m (Rathje, Abrahamson & Bray 1998): Σ C_i²/f_i / Σ C_i² over
  0.25 ≤ f_i ≤ 20 Hz, with C_i the Fourier amplitudes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.ndimage import uniform_filter1d

from cosim.ground_motion.processing import baseline_correct
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2

SMOOTHING_BAND_HZ = 0.2
"""Width of the running-mean smoothing of Fourier spectra for the peak frequency [Hz]."""


def peak_ground_acceleration(acc: np.ndarray, dt_s: float) -> tuple[float, float]:
    """Signed PGA [m/s²] and its time [s] (first sample of largest |a|)."""
    acc = np.asarray(acc, dtype=float)
    k = int(np.argmax(np.abs(acc)))
    return float(acc[k]), k * dt_s


def velocity(acc: np.ndarray, dt_s: float, baseline_order: int | None = 0) -> np.ndarray:
    """Ground velocity [m/s] from zero at t = 0, after an optional baseline correction.

    ``baseline_order`` is the degree of the polynomial removed from the acceleration first
    (None: none).
    """
    acc = np.asarray(acc, dtype=float)
    if baseline_order is not None:
        acc = baseline_correct(acc, dt_s, baseline_order, "acceleration")
    return cumulative_trapezoid(acc, dx=dt_s, initial=0.0)


def peak_ground_velocity(acc: np.ndarray, dt_s: float, baseline_order: int | None = 0) -> float:
    """PGV [m/s]: max |v| of :func:`velocity`."""
    return float(np.max(np.abs(velocity(acc, dt_s, baseline_order))))


def husid(acc: np.ndarray, dt_s: float) -> np.ndarray:
    """Running Arias intensity π/(2g)·∫₀ᵗ a² dt [m/s], shape (n,)."""
    acc = np.asarray(acc, dtype=float)
    return np.pi / (2 * STANDARD_GRAVITY_MPS2) * cumulative_trapezoid(acc**2, dx=dt_s, initial=0.0)


def arias_intensity(acc: np.ndarray, dt_s: float) -> float:
    """Arias intensity I_A [m/s]."""
    return float(husid(acc, dt_s)[-1])


def significant_duration(
    acc: np.ndarray, dt_s: float, lower: float = 0.05, upper: float = 0.95
) -> tuple[float, float]:
    """Times [s] at which the Husid curve reaches ``lower`` and ``upper`` of I_A
    (linear interpolation); their difference is the significant duration."""
    curve = husid(acc, dt_s)
    if curve[-1] <= 0.0:
        raise ValueError("significant duration of a zero record is undefined")
    fraction = curve / curve[-1]
    times = np.arange(fraction.size) * dt_s
    return float(np.interp(lower, fraction, times)), float(np.interp(upper, fraction, times))


def arias_duration(acc: np.ndarray, dt_s: float) -> float:
    """5–95 % significant (Arias) duration D5-95 [s]."""
    start, end = significant_duration(acc, dt_s)
    return end - start


def fourier_amplitude(acc: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Fourier amplitude spectrum.

    Returns
    -------
    frequencies_hz, amplitude
        Frequencies [Hz] and dt·|FFT(a)| [m/s], each shape (n // 2 + 1,).
    """
    acc = np.asarray(acc, dtype=float)
    return np.fft.rfftfreq(acc.size, dt_s), np.abs(np.fft.rfft(acc)) * dt_s


def smoothed_fourier_amplitude(
    acc: np.ndarray, dt_s: float, band_hz: float = SMOOTHING_BAND_HZ
) -> tuple[np.ndarray, np.ndarray]:
    """Fourier amplitude smoothed by a running mean over ``band_hz`` (``uniform_filter1d``)."""
    freqs, amplitude = fourier_amplitude(acc, dt_s)
    width = max(1, round(band_hz / freqs[1]))
    return freqs, uniform_filter1d(amplitude, size=width, mode="nearest")


def fourier_peak_frequency(
    acc: np.ndarray, dt_s: float, band_hz: float = SMOOTHING_BAND_HZ
) -> float:
    """Frequency [Hz] of the maximum of the smoothed Fourier amplitude spectrum."""
    freqs, amplitude = smoothed_fourier_amplitude(acc, dt_s, band_hz)
    return float(freqs[int(np.argmax(amplitude))])


def mean_period(acc: np.ndarray, dt_s: float, f_min: float = 0.25, f_max: float = 20.0) -> float:
    """Mean period T_m [s] (Rathje et al. 1998) over f_min ≤ f ≤ f_max [Hz]; NaN when the
    record has no Fourier amplitude in that band (too short: no frequency of its grid lies
    there, or zero there)."""
    freqs, amplitude = fourier_amplitude(acc, dt_s)
    band = (freqs >= f_min) & (freqs <= f_max)
    power = amplitude[band] ** 2
    total = float(np.sum(power))
    if total == 0.0:
        return math.nan
    return float(np.sum(power / freqs[band]) / total)


@dataclass(frozen=True)
class IntensityMeasures:
    """The summary of one component printed by ``cosim record`` (SI units)."""

    npts: int
    dt_s: float
    pga_mps2: float
    pga_time_s: float
    pgv_mps: float
    arias_intensity_mps: float
    arias_start_s: float
    arias_end_s: float
    arias_duration_s: float
    fourier_peak_hz: float
    mean_period_s: float

    @property
    def pga_g(self) -> float:
        """Signed PGA in units of g."""
        return self.pga_mps2 / STANDARD_GRAVITY_MPS2

    def as_dict(self) -> dict[str, float | int]:
        """The measures as a plain dictionary, plus ``pga_g``."""
        return {**asdict(self), "pga_g": self.pga_g}


def intensity_measures(acc: np.ndarray, dt_s: float) -> IntensityMeasures:
    """All measures of one component (see the module docstring for the definitions).

    Raises
    ------
    ValueError
        Every sample is zero: the significant duration is undefined.
    """
    acc = np.asarray(acc, dtype=float)
    pga, t_pga = peak_ground_acceleration(acc, dt_s)
    start, end = significant_duration(acc, dt_s)
    return IntensityMeasures(
        npts=int(acc.size),
        dt_s=float(dt_s),
        pga_mps2=pga,
        pga_time_s=t_pga,
        pgv_mps=peak_ground_velocity(acc, dt_s),
        arias_intensity_mps=arias_intensity(acc, dt_s),
        arias_start_s=start,
        arias_end_s=end,
        arias_duration_s=end - start,
        fourier_peak_hz=fourier_peak_frequency(acc, dt_s),
        mean_period_s=mean_period(acc, dt_s),
    )
