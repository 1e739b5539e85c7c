"""Band-pass filter, baseline correction and resampling on signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from cosim.ground_motion.processing import (
    bandpass,
    bandpass_sos,
    baseline_correct,
    integrate,
    resample,
)

DT = 0.005
T = np.arange(int(40.0 / DT)) * DT
INTERIOR = slice(int(10 / DT), int(30 / DT))  # away from the filter's edge transients
LOW_HZ, HIGH_HZ = 0.5, 25.0


def sine(f_hz: float) -> np.ndarray:
    return np.sin(2 * np.pi * f_hz * T)


@pytest.mark.parametrize("f_hz", [0.1, 0.5, 2.0, 8.0, 25.0, 40.0])
def test_bandpass_gain_on_sinusoids_is_butterworth_squared(f_hz):
    """Forward-backward filtering multiplies a sinusoid by |H(f)|², |H| computed
    independently by ``scipy.signal.sosfreqz``, with no phase shift. Away from the edges
    (10 s margins, over 15 decay times 1/(ζω) of the 0.5 Hz corner poles) the edge
    transients are below 1e-6, so the output agrees to 1e-4 of the input amplitude."""
    out = bandpass(sine(f_hz), DT, LOW_HZ, HIGH_HZ, order=4)
    _, h = signal.sosfreqz(bandpass_sos(DT, LOW_HZ, HIGH_HZ, 4), worN=[f_hz], fs=1 / DT)
    expected = np.abs(h[0]) ** 2 * sine(f_hz)
    np.testing.assert_allclose(out[INTERIOR], expected[INTERIOR], atol=1e-4)


def test_bandpass_is_zero_phase_and_passes_band_centre():
    """In the pass band the gain of a 4th-order Butterworth squared is 1 within 1e-5 at
    2–3.3 Hz (corners 0.5 and 25 Hz) and the filter has zero phase, so the output equals the
    input pointwise within 1e-4 away from the edges (a phase lag of 1 ms would already give
    an error of 2π·3.3·0.001 ≈ 2e-2)."""
    x = sine(2.0) + 0.5 * np.cos(2 * np.pi * 3.3 * T)
    np.testing.assert_allclose(bandpass(x, DT, LOW_HZ, HIGH_HZ)[INTERIOR], x[INTERIOR], atol=1e-4)


def test_stop_band_sinusoid_is_removed():
    """A 0.1 Hz sinusoid is 2.3 octaves below the 0.5 Hz corner: an 8th-order
    roll-off (order 4, applied twice) leaves |H|² < (0.1/0.5)^8 ≈ 3e-6."""
    out = bandpass(sine(0.1), DT, LOW_HZ, None)
    assert np.max(np.abs(out[INTERIOR])) < 1e-5


def test_bandpass_rejects_corners_outside_nyquist():
    with pytest.raises(ValueError, match="outside"):
        bandpass(sine(1.0), DT, 0.1, 150.0)


@pytest.mark.parametrize(
    "target, order, tolerance",
    [("acceleration", 1, 1e-2), ("velocity", 2, 1e-5), ("displacement", 3, 1e-5)],
)
def test_baseline_correction_removes_a_polynomial_drift(target, order, tolerance):
    """A 3 Hz unit oscillation (120 whole cycles) plus an acceleration drift a0 + a1·t;
    without correction the velocity would drift by a0·T + a1·T²/2 = 3.6 m/s. A fit on the
    acceleration also takes the oscillation's own projection on a line over the window, of
    order 1/(ωT) ≈ 1.3e-3 of its amplitude and largest at the ends (measured 8e-3); a fit
    on the velocity or displacement sees the oscillation integrated, 1/ω and 1/ω² smaller,
    and the drift's polynomial exactly (measured 1.8e-6). The velocity drift left is
    measured 2.4e-4 m/s, bounded at 1e-3 (the oscillation's velocity amplitude is 0.053)."""
    oscillation = np.sin(2 * np.pi * 3.0 * T)
    drift = 0.05 + 0.002 * T
    corrected = baseline_correct(oscillation + drift, DT, order=order, target=target)
    velocity = integrate(corrected, DT)
    np.testing.assert_allclose(corrected, oscillation, atol=tolerance)
    assert abs(velocity[-1] - velocity[0]) < 1e-3


def test_baseline_correction_of_acceleration_is_least_squares_detrend():
    """Degree-1 correction on acceleration equals scipy.signal.detrend (linear)."""
    x = np.random.default_rng(0).standard_normal(T.size) + 0.3 + 0.01 * T
    np.testing.assert_allclose(
        baseline_correct(x, DT, 1, "acceleration"), signal.detrend(x, type="linear"), atol=1e-10
    )


def test_baseline_correction_works_column_wise():
    """Columns of a (n, 3) array are corrected as if one at a time."""
    rng = np.random.default_rng(1)
    x = rng.standard_normal((T.size, 3)) + np.array([0.1, 0.2, 0.3])
    stacked = baseline_correct(x, DT, 2, "velocity")
    for i in range(3):
        np.testing.assert_allclose(stacked[:, i], baseline_correct(x[:, i], DT, 2, "velocity"))


@pytest.mark.parametrize("method", ["linear", "polyphase"])
@pytest.mark.parametrize("step", [0.001, 0.002, 0.01])
def test_resampling_a_slow_sinusoid(method, step):
    """A 1 Hz sinusoid sampled at 200 Hz: linear interpolation errs by at most
    (2π f dt)²/8 ≈ 1.2e-3 of the amplitude; the polyphase filter is band-limited and
    exact to its filter ripple (measured up to 6.5e-4, bounded at 2e-3; ends excluded, where
    it has edge effects)."""
    f = 1.0
    out = resample(np.sin(2 * np.pi * f * T), DT, step, method)
    t_new = np.arange(out.size) * step
    assert t_new[-1] <= T[-1] + 1e-12 and T[-1] - t_new[-1] < step
    inner = slice(int(1.0 / step), -int(1.0 / step))
    tolerance = (2 * np.pi * f * DT) ** 2 / 8 + 1e-12 if method == "linear" else 2e-3
    np.testing.assert_allclose(out[inner], np.sin(2 * np.pi * f * t_new[inner]), atol=tolerance)
