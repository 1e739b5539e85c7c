"""The shared Managua ESSO records (PEER RSN 95 and 96) against reference README §5.

The files are read from ../shared/ground-motions (``managua_dir`` skips when absent); they
are never copied into the project.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.ground_motion.at2 import read_at2
from cosim.ground_motion.intensity import intensity_measures
from cosim.ground_motion.motion import GroundMotion
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2

# file, NPTS, DT, PGA [g], time of PGA [s], PGV [cm/s], D5-95 [s], Fourier peak [Hz]
RSN96 = [
    ("RSN96_MANAGUA_B-ESO090.AT2", 9577, 0.005, -0.2628, 1.985, 25.4, 8.05, 2.3),
    ("RSN96_MANAGUA_B-ESO180.AT2", 9578, 0.005, 0.2209, 1.44, 17.9, 7.64, 2.8),
    ("RSN96_MANAGUA_B-ESODWN.AT2", 9578, 0.005, 0.1825, 1.94, 5.4, 6.39, 5.8),
]
RSN95 = [
    ("RSN95_MANAGUA_A-ESO090.AT2", 9139, 0.372),
    ("RSN95_MANAGUA_A-ESO180.AT2", 9138, 0.330),
    ("RSN95_MANAGUA_A-ESODWN.AT2", 9138, 0.307),
]


@pytest.mark.parametrize("name, npts, dt, pga, t_pga, pgv, d595, f_peak", RSN96)
def test_rsn96_header_and_peak(managua_dir, name, npts, dt, pga, t_pga, pgv, d595, f_peak):
    """NPTS and DT exactly; PGA to the table's 4 decimals (±5e-5 g); its time to the
    sample (±dt/2)."""
    record = read_at2(managua_dir / name)
    assert record.npts == npts
    assert record.dt_s == pytest.approx(dt, rel=1e-12)
    m = intensity_measures(record.acceleration_mps2, record.dt_s)
    assert m.pga_g == pytest.approx(pga, abs=5e-5)
    assert m.pga_time_s == pytest.approx(t_pga, abs=dt / 2)


@pytest.mark.parametrize("name, npts, dt, pga, t_pga, pgv, d595, f_peak", RSN96)
def test_rsn96_velocity_duration_spectrum(
    managua_dir, name, npts, dt, pga, t_pga, pgv, d595, f_peak
):
    """PGV to the table's 0.1 cm/s (±0.05), D5-95 to its 0.01 s (±0.01: the table rounds
    8.057 down), smoothed Fourier peak to its 0.1 Hz (±0.05 Hz)."""
    record = read_at2(managua_dir / name)
    m = intensity_measures(record.acceleration_mps2, record.dt_s)
    assert 100 * m.pgv_mps == pytest.approx(pgv, abs=0.05)
    assert m.arias_duration_s == pytest.approx(d595, abs=0.01)
    assert m.fourier_peak_hz == pytest.approx(f_peak, abs=0.05)


def test_rsn96_east_west_mean_frequency(managua_dir):
    """README §5: the raw E–W record's mean frequency 1/T_m is 1.65 Hz (to ±0.005 Hz)."""
    record = read_at2(managua_dir / RSN96[0][0])
    m = intensity_measures(record.acceleration_mps2, record.dt_s)
    assert 1 / m.mean_period_s == pytest.approx(1.65, abs=0.005)


@pytest.mark.parametrize("name, npts, pga", RSN95)
def test_rsn95_mainshock(managua_dir, name, npts, pga):
    """NPTS exactly, DT 0.005 s, |PGA| to the README's 3 decimals (±5e-4 g)."""
    record = read_at2(managua_dir / name)
    assert record.npts == npts
    assert record.dt_s == pytest.approx(0.005, rel=1e-12)
    peak = np.max(np.abs(record.acceleration_mps2)) / STANDARD_GRAVITY_MPS2
    assert peak == pytest.approx(pga, abs=5e-4)


def test_rsn96_three_components_on_east_north_up(managua_dir):
    """ESO090 is East, ESO180 is South (North = −180), DWN is down (Up = −DWN); the
    shorter E–W component (9577 points) is padded to 9578."""
    paths = [managua_dir / row[0] for row in RSN96]
    motion = GroundMotion.from_files(paths)
    raw = [read_at2(p).acceleration_mps2 for p in paths]
    assert motion.npts == 9578 and not motion.synthetic
    np.testing.assert_array_equal(motion.acceleration_enu[:9577, 0], raw[0])
    np.testing.assert_array_equal(motion.acceleration_enu[:, 1], -raw[1])
    np.testing.assert_array_equal(motion.acceleration_enu[:, 2], -raw[2])
    assert motion.sources == tuple(row[0] for row in RSN96)
    assert motion.label == "Managua Nicaragua-02, 12/23/1972, Managua ESSO"


def test_band_pass_of_rsn96_east_west_leaves_no_displacement_drift(managua_dir):
    """The raw E–W record ends at rest (0.00 cm) with a peak displacement of 9.8 cm. Filtered
    at 0.1–25 Hz with the record padded by zeros first, its displacement ends within 2 cm of
    rest (measured 0.94 cm) and peaks within 10 % of the raw one (10.44 cm). Without the
    padding it ended at −37.5 cm."""
    from cosim.ground_motion.processing import bandpass

    record = read_at2(managua_dir / "RSN96_MANAGUA_B-ESO090.AT2")
    dt = record.dt_s

    def displacement(acc: np.ndarray) -> np.ndarray:
        velocity = np.concatenate([[0.0], np.cumsum((acc[1:] + acc[:-1]) / 2 * dt)])
        return np.concatenate([[0.0], np.cumsum((velocity[1:] + velocity[:-1]) / 2 * dt)])

    raw = displacement(record.acceleration_mps2)
    filtered = displacement(bandpass(record.acceleration_mps2, dt, 0.1, 25.0))
    assert abs(raw[-1]) < 1e-3
    assert abs(filtered[-1]) < 0.02
    assert np.abs(filtered).max() == pytest.approx(np.abs(raw).max(), rel=0.10)
