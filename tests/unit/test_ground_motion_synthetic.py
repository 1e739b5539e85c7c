"""The synthetic default record: targets, reproducibility, labelling, and the method's spread."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.ground_motion.intensity import (
    arias_duration,
    fourier_peak_frequency,
    peak_ground_acceleration,
)
from cosim.ground_motion.synthetic import (
    DEFAULT_SEED,
    SyntheticParameters,
    default_motion,
    envelope,
    envelope_peak_time,
    filter_peak_frequency,
    ground_frequency_for_peak,
    synthetic_motion,
)
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2

TARGETS = SyntheticParameters()
PGA_G = [c.pga_g for c in TARGETS.components]
DURATION_S = [c.arias_duration_s for c in TARGETS.components]
FREQUENCY_HZ = [c.dominant_frequency_hz for c in TARGETS.components]


@pytest.fixture(scope="module")
def motion():
    return default_motion()


def test_default_record_is_labelled_synthetic(motion):
    assert motion.synthetic
    assert "SYNTHETIC" in motion.display_label
    assert all("synthetic" in source for source in motion.sources)


def test_the_label_names_the_seed_and_the_scale(motion):
    """Motions differing only in their seed or their scale have different labels."""
    assert motion.display_label.endswith(f", seed {DEFAULT_SEED}")
    other = synthetic_motion(SyntheticParameters(seed=DEFAULT_SEED + 1, duration_s=2.0))
    assert other.display_label.endswith(f", seed {DEFAULT_SEED + 1}")
    assert motion.scaled(2.0).display_label == motion.display_label + ", scaled ×2"
    assert motion.scaled(2.0).scaled(0.5).display_label == motion.display_label


def test_default_record_pga_is_the_target(motion):
    """Each component is scaled to its target |PGA|: 0.26 / 0.22 / 0.18 g to round-off."""
    for column, target in enumerate(PGA_G):
        pga, _ = peak_ground_acceleration(motion.acceleration_enu[:, column], motion.dt_s)
        assert abs(pga) / STANDARD_GRAVITY_MPS2 == pytest.approx(target, rel=1e-12)


def test_default_record_duration_and_frequency_near_targets(motion):
    """The default seed is the first from 1972 whose 5–95 % Arias duration and smoothed
    Fourier peaks (0.2 Hz and 1 Hz running means) lie within 10 % of the targets
    (8.0 / 7.6 / 6.4 s; 2.3 / 2.3 / 5.8 Hz); this checks that the embedded record meets it."""
    for column in range(3):
        acc = motion.acceleration_enu[:, column]
        assert arias_duration(acc, motion.dt_s) == pytest.approx(DURATION_S[column], rel=0.10)
        for band in (0.2, 1.0):
            assert fourier_peak_frequency(acc, motion.dt_s, band) == pytest.approx(
                FREQUENCY_HZ[column], rel=0.10
            )


def test_same_seed_same_motion_other_seed_other_motion(motion):
    """A seeded PCG64 stream makes the motion bit-identical on every call."""
    again = synthetic_motion(SyntheticParameters(seed=TARGETS.seed))
    np.testing.assert_array_equal(again.acceleration_enu, motion.acceleration_enu)
    other = synthetic_motion(SyntheticParameters(seed=TARGETS.seed + 1))
    assert not np.allclose(other.acceleration_enu, motion.acceleration_enu)


def test_method_is_unbiased_over_seeds():
    """Over 20 other seeds the medians of duration and dominant frequency (1 Hz smoothing)
    lie near the targets: the single-seed scatter is about 11 % (duration) and 9 %
    (frequency), so the median of 20 scatters by about 1.25·σ/√20 ≈ 3 % and 2.5 %; the
    tolerances are 10 % and 6 %, which also cover the small bias of finite records."""
    durations, frequencies = [], []
    for seed in range(100, 120):
        m = synthetic_motion(SyntheticParameters(seed=seed))
        durations.append([arias_duration(m.acceleration_enu[:, i], m.dt_s) for i in range(3)])
        frequencies.append(
            [fourier_peak_frequency(m.acceleration_enu[:, i], m.dt_s, 1.0) for i in range(3)]
        )
    np.testing.assert_allclose(np.median(durations, axis=0), DURATION_S, rtol=0.10)
    np.testing.assert_allclose(np.median(frequencies, axis=0), FREQUENCY_HZ, rtol=0.06)


def _clough_penzien_gain(f_hz: np.ndarray, f_g: float, zeta_g: float) -> np.ndarray:
    """|H_KT·H_CP| at f [Hz], written out from the formulas of the synthetic module's
    docstring (not through its code): r = f/f_g, r_f = f/(0.1·f_g), ζ_f = 0.7,
    |H_KT|² = (1 + (2ζ_g r)²)/((1 − r²)² + (2ζ_g r)²), |H_CP| = r_f²/|1 − r_f² + 2iζ_f r_f|."""
    r, r_f = f_hz / f_g, f_hz / (0.1 * f_g)
    kanai_tajimi = np.sqrt((1 + (2 * zeta_g * r) ** 2)
                           / ((1 - r**2) ** 2 + (2 * zeta_g * r) ** 2))
    high_pass = r_f**2 / np.sqrt((1 - r_f**2) ** 2 + (2 * 0.7 * r_f) ** 2)
    return kanai_tajimi * high_pass


def test_filter_peak_is_placed_at_the_target():
    """The Kanai–Tajimi frequency is chosen so that |H_KT·H_CP| peaks at the target. The
    gain is evaluated independently (closed form above) on a grid of 1e-6 relative spacing
    over 0.5–1.5 × the target: its maximum lies at the target to the grid (measured: on the
    grid point of the target itself; f_g = 1.02135 × the target). The peak moves with f_g
    (the filter depends on f/f_g only), so 2e-6 holds f_g to 2e-6; the module's own search
    (filter_peak_frequency, xatol 1e-6 Hz) agrees to 1e-7."""
    for target in (2.3, 5.8):
        f_g = ground_frequency_for_peak(target, 0.15)
        f = target * np.linspace(0.5, 1.5, 1_000_001)
        peak = f[np.argmax(_clough_penzien_gain(f, f_g, 0.15))]
        assert peak == pytest.approx(target, rel=2e-6)
        assert filter_peak_frequency(f_g, 0.15) == pytest.approx(target, rel=1e-6)


def test_envelope_gives_the_expected_arias_duration():
    """For a deterministic envelope the Husid curve is ∫e²; its 5–95 % span computed by
    quadrature on a fine grid equals the target the peak time was set for (1e-3 s)."""
    t = np.arange(0.0, 80.0, 0.001)
    e2 = envelope(t, envelope_peak_time(8.0)) ** 2
    husid = np.cumsum(e2) / np.sum(e2)
    assert np.interp(0.95, husid, t) - np.interp(0.05, husid, t) == pytest.approx(8.0, abs=1e-3)
