"""Intensity measures against closed forms for sinusoids and pulses."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.ground_motion.intensity import (
    arias_duration,
    arias_intensity,
    fourier_amplitude,
    fourier_peak_frequency,
    intensity_measures,
    mean_period,
    peak_ground_acceleration,
    peak_ground_velocity,
)
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2

DT = 0.005
DURATION = 20.0
T = np.arange(round(DURATION / DT)) * DT  # N·dt = 20 s, a whole number of periods
F = 2.0  # Hz, 40 whole cycles over the record
A = 3.0  # m/s²
WAVE = A * np.cos(2 * np.pi * F * T)


def test_pga_and_its_time():
    """|PGA| = A at t = 0 for A·cos; a sharper negative spike is found with its sign."""
    assert peak_ground_acceleration(WAVE, DT) == (pytest.approx(A), 0.0)
    spiked = WAVE.copy()
    spiked[1234] = -4.0
    assert peak_ground_acceleration(spiked, DT) == (-4.0, pytest.approx(1234 * DT))


def test_pgv_of_a_cosine_is_a_over_omega():
    """v = A/ω·sin(ωt): PGV = A/(2πF); the trapezoidal rule at 100 samples a cycle errs by
    (ωΔt)²/12 ≈ 3e-4 relative, the mean removal by less than 1e-4."""
    assert peak_ground_velocity(WAVE, DT) == pytest.approx(A / (2 * np.pi * F), rel=1e-3)


def test_arias_intensity_and_duration_of_a_stationary_sine():
    """I_A = π/(2g)·A²·T/2 for whole cycles; a constant-amplitude Husid curve is a straight
    line, so D5-95 = 0.9·T. The oscillation of a² about its mean moves a crossing t_p by
    −sin(2ωt_p)/(2ω), which is zero at 1 s and 19 s (whole cycles), so the duration is 18 s
    to the sample grid (the crossings are taken on samples): within one step DT (measured
    4.5e-3 s)."""
    expected = np.pi / (2 * STANDARD_GRAVITY_MPS2) * A**2 * DURATION / 2
    assert arias_intensity(WAVE, DT) == pytest.approx(expected, rel=1e-3)
    assert arias_duration(WAVE, DT) == pytest.approx(0.9 * DURATION, abs=DT)


def test_fourier_amplitude_of_a_sinusoid_and_its_peak():
    """For whole cycles the DFT of A·cos has one line at F of height A·N·dt/2 = A·T/2 [m/s],
    the rectangle rule's value of |∫ a e^{-iωt} dt| (to one sample, 1/N relative)."""
    freqs, amplitude = fourier_amplitude(WAVE, DT)
    k = int(np.argmax(amplitude))
    assert freqs[k] == pytest.approx(F, abs=1 / DURATION)
    assert amplitude[k] == pytest.approx(A * DURATION / 2, rel=2 / T.size)
    assert fourier_peak_frequency(WAVE, DT) == pytest.approx(F, abs=1 / DURATION)


def test_mean_period_of_one_and_two_lines():
    """One line: T_m = 1/F. Two lines of amplitudes C1, C2 at f1, f2:
    T_m = (C1²/f1 + C2²/f2)/(C1² + C2²) (Rathje et al. 1998, eq. 1). Exact up to the
    leakage of whole-cycle lines (none) and round-off (1e-9)."""
    assert mean_period(WAVE, DT) == pytest.approx(1 / F, rel=1e-9)
    c1, c2, f2 = A, 1.5, 5.0
    two = WAVE + c2 * np.sin(2 * np.pi * f2 * T)
    expected = (c1**2 / F + c2**2 / f2) / (c1**2 + c2**2)
    assert mean_period(two, DT) == pytest.approx(expected, rel=1e-9)


def test_measures_bundle_is_consistent():
    m = intensity_measures(WAVE, DT)
    assert m.npts == T.size and m.dt_s == DT
    assert m.pga_g == pytest.approx(A / STANDARD_GRAVITY_MPS2)
    assert m.arias_end_s - m.arias_start_s == pytest.approx(m.arias_duration_s)
