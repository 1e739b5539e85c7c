"""The embedded default record: a seeded synthetic three-component ground motion.

Method (non-stationary filtered white noise, e.g. Clough & Penzien, *Dynamics of Structures*,
§24; Saragoni & Hart 1974 for the envelope), for each component independently:

1. Gaussian white noise w_k from ``numpy.random.Generator(PCG64(seed))`` (one stream, drawn
   east, north, up sample by sample), so that the motion is the same on every run and platform
   for a given seed and numpy's stream guarantee.
2. Clough–Penzien filter: the Kanai–Tajimi ground filter
   H_KT(s) = (2ζ_g ω_g s + ω_g²)/(s² + 2ζ_g ω_g s + ω_g²) followed by the high-pass
   H_CP(s) = s²/(s² + 2ζ_f ω_f s + ω_f²), ω_f = 0.1 ω_g, ζ_f = 0.7 (no resonance of its own),
   which removes the spurious low-frequency content of H_KT. Discretised by the bilinear
   transform (``scipy.signal``), applied causally from rest. ω_g is chosen so that the peak
   of |H_KT H_CP| lies at the target dominant frequency.
3. Saragoni–Hart envelope e(t) = (t/t_p)^b · exp(b(1 − t/t_p)) with b = 1. For stationary
   noise the expected Husid curve is ∝ ∫e² dt, a gamma distribution of shape 2b + 1 and rate
   2b/t_p, so t_p is set to give the target 5–95 % Arias duration in expectation.
4. Baseline correction (linear trend of the velocity removed) and scaling to the target |PGA|.

The ground damping ratio is ζ_g = 0.15, low enough that the spectral peak of a single
realisation stands out of the random scatter of its Fourier amplitudes.

The default parameters resemble the 1972 Managua M5.2 aftershock at Managua ESSO (PEER RSN 96,
reference README §5): PGA 0.26 / 0.22 / 0.18 g (E–W / N–S / vertical), 5–95 % Arias durations
8.0 / 7.6 / 6.4 s, dominant frequencies 2.3 Hz horizontal and 5.8 Hz vertical. The result is
not that record and is labelled SYNTHETIC wherever it is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.ground_motion.motion import GroundMotion
from cosim.ground_motion.processing import baseline_correct
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2

DEFAULT_SEED = 1972
"""Seed of the embedded default record.

Chosen as a record is chosen from a catalogue: the first seed from 1972 upward whose
realisation has, on all three components, a 5–95 % Arias duration and a smoothed Fourier peak
(0.2 Hz and 1 Hz running means) within 10 % of the targets. Other seeds scatter around the
targets (docs/ground-motion.md gives the spread).
"""

ENVELOPE_EXPONENT = 1.0
"""Exponent b of the Saragoni–Hart envelope."""

HIGH_PASS_RATIO = 0.1
"""ω_f / ω_g of the Clough–Penzien high-pass filter."""

HIGH_PASS_DAMPING = 0.7
"""Damping ratio ζ_f of the Clough–Penzien high-pass filter (about Butterworth: no peak)."""


@dataclass(frozen=True)
class SyntheticComponent:
    """Targets of one synthetic component.

    Attributes
    ----------
    pga_g
        Target |PGA| [g]; the component is scaled to it exactly.
    arias_duration_s
        Expected 5–95 % Arias duration [s].
    dominant_frequency_hz
        Frequency of the peak of the filter's amplitude response [Hz].
    damping_ratio
        Ground damping ratio ζ_g of the Kanai–Tajimi filter.
    """

    pga_g: float
    arias_duration_s: float
    dominant_frequency_hz: float
    damping_ratio: float = 0.15


@dataclass(frozen=True)
class SyntheticParameters:
    """Parameters of a synthetic three-component motion (east, north, up)."""

    east: SyntheticComponent = SyntheticComponent(0.26, 8.0, 2.3)
    north: SyntheticComponent = SyntheticComponent(0.22, 7.6, 2.3)
    up: SyntheticComponent = SyntheticComponent(0.18, 6.4, 5.8)
    dt_s: float = 0.005
    duration_s: float = 30.0
    seed: int = DEFAULT_SEED
    label: str = "SYNTHETIC Managua-like M5.2 motion (Clough-Penzien filtered noise)"

    @property
    def components(self) -> tuple[SyntheticComponent, SyntheticComponent, SyntheticComponent]:
        """The three component targets in the order east, north, up."""
        return (self.east, self.north, self.up)


def clough_penzien_tf(
    ground_frequency_rad: float, damping_ratio: float
) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (descending powers of s) of H_KT(s)·H_CP(s)."""
    wg, zg = ground_frequency_rad, damping_ratio
    wf = HIGH_PASS_RATIO * wg
    num = np.polymul([2 * zg * wg, wg**2], [1.0, 0.0, 0.0])
    den = np.polymul([1.0, 2 * zg * wg, wg**2], [1.0, 2 * HIGH_PASS_DAMPING * wf, wf**2])
    return num, den


def filter_peak_frequency(ground_frequency_hz: float, damping_ratio: float) -> float:
    """Frequency [Hz] of the maximum of |H_KT H_CP| for a ground frequency f_g [Hz]."""
    from scipy import optimize  # on first use: slow to import

    num, den = clough_penzien_tf(2 * np.pi * ground_frequency_hz, damping_ratio)

    def negative_gain(f_hz: float) -> float:
        s = 2j * np.pi * f_hz
        return -abs(np.polyval(num, s) / np.polyval(den, s))

    result = optimize.minimize_scalar(
        negative_gain,
        bounds=(0.2 * ground_frequency_hz, 2.0 * ground_frequency_hz),
        method="bounded",
        options={"xatol": 1e-6},
    )
    return float(result.x)


def ground_frequency_for_peak(peak_hz: float, damping_ratio: float) -> float:
    """Kanai–Tajimi frequency f_g [Hz] whose filter response peaks at ``peak_hz``."""
    # The peak scales with f_g (the filter depends on s/ω_g only), so one ratio suffices.
    return peak_hz / filter_peak_frequency(1.0, damping_ratio)


def envelope_peak_time(arias_duration_s: float, exponent: float = ENVELOPE_EXPONENT) -> float:
    """Peak time t_p [s] of the envelope giving the expected 5–95 % Arias duration."""
    from scipy import stats  # on first use: slow to import

    shape = 2 * exponent + 1
    spread = stats.gamma.ppf(0.95, shape) - stats.gamma.ppf(0.05, shape)
    rate = spread / arias_duration_s  # rate of e² in time, = 2b/t_p
    return 2 * exponent / rate


def envelope(
    times_s: np.ndarray, peak_time_s: float, exponent: float = ENVELOPE_EXPONENT
) -> np.ndarray:
    """Saragoni–Hart envelope (t/t_p)^b·exp(b(1 − t/t_p)), maximum 1 at t_p."""
    x = np.asarray(times_s, dtype=float) / peak_time_s
    return x**exponent * np.exp(exponent * (1.0 - x))


def synthetic_component(noise: np.ndarray, dt_s: float, target: SyntheticComponent) -> np.ndarray:
    """One component [m/s²] from unit white noise ``noise`` (n,): filter, envelope,
    baseline correction, scaling to the target |PGA|."""
    from scipy import signal  # on first use: slow to import (about 1 s)

    f_g = ground_frequency_for_peak(target.dominant_frequency_hz, target.damping_ratio)
    num, den = clough_penzien_tf(2 * np.pi * f_g, target.damping_ratio)
    b, a = signal.bilinear(num, den, fs=1.0 / dt_s)
    filtered = signal.lfilter(b, a, noise)
    times = np.arange(noise.size) * dt_s
    shaped = filtered * envelope(times, envelope_peak_time(target.arias_duration_s))
    corrected = baseline_correct(shaped, dt_s, order=1, target="velocity")
    return corrected * (target.pga_g * STANDARD_GRAVITY_MPS2 / np.max(np.abs(corrected)))


def synthetic_motion(parameters: SyntheticParameters | None = None) -> GroundMotion:
    """The seeded synthetic three-component motion (default: the embedded default record).

    Parameters
    ----------
    parameters
        Targets, grid and seed; :class:`SyntheticParameters` defaults when omitted.

    Returns
    -------
    GroundMotion
        East, north, up [m/s²] from t = 0 on the grid k·dt_s, ``synthetic=True``.
    """
    p = parameters or SyntheticParameters()
    n = round(p.duration_s / p.dt_s) + 1
    rng = np.random.Generator(np.random.PCG64(p.seed))
    noise = rng.standard_normal((n, 3))
    columns = [
        synthetic_component(noise[:, i], p.dt_s, target) for i, target in enumerate(p.components)
    ]
    sources = tuple(f"synthetic {name}, seed {p.seed}" for name in ("east", "north", "up"))
    return GroundMotion(
        dt_s=p.dt_s,
        acceleration_enu=np.column_stack(columns),
        label=f"{p.label}, seed {p.seed}",
        sources=sources,
        synthetic=True,
        processing_log=(
            "Clough-Penzien filtered noise, Saragoni-Hart envelope",
            "baseline correction, degree 1 on velocity",
            "scaled to target PGA",
        ),
    )


def default_motion() -> GroundMotion:
    """The embedded default record (:func:`synthetic_motion` with default parameters)."""
    return synthetic_motion()
