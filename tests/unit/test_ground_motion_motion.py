"""GroundMotion: PEER component orientation, evaluation in time, processing chain."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.errors import RecordError
from cosim.ground_motion.at2 import AccelerationRecord
from cosim.ground_motion.components import horizontal, orientation_from_label, vertical
from cosim.ground_motion.motion import GroundMotion

DT = 0.01
N = 400
RNG = np.random.default_rng(3)


def record(component: str, values: np.ndarray, stem: str = "X") -> AccelerationRecord:
    return AccelerationRecord(
        path=Path(f"{stem}.AT2"),
        title="t",
        event="e",
        component=component,
        dt_s=DT,
        acceleration_mps2=values,
        header_style="NGA-West2",
    )


def test_peer_labels_name_the_positive_sense():
    """ESO090 points East, ESO180 South (= −North), ESO270 West; DWN down, UP up."""
    assert orientation_from_label("90").direction_enu == (1.0, 0.0, 0.0)
    assert orientation_from_label("180").direction_enu == (0.0, -1.0, 0.0)
    assert orientation_from_label("RSN96_MANAGUA_B-ESO270").direction_enu == (-1.0, 0.0, 0.0)
    assert orientation_from_label("DWN").direction_enu == (0.0, 0.0, -1.0)
    assert orientation_from_label("RSN96_MANAGUA_B-ESODWN").direction_enu == (0.0, 0.0, -1.0)
    assert orientation_from_label("UP").direction_enu == (0.0, 0.0, 1.0)
    assert orientation_from_label("transverse") is None


def test_channel_codes_are_not_read_as_bearings():
    """HN1, HN2, BH1 (a seismometer channel and its number) name no azimuth: they had been
    read as bearings of 1° and 2°, and three such records resolved into E, N, Up came out
    about 100 times stronger than recorded. PEER's station code with a three-digit azimuth
    still is one."""
    for code in ("HN1", "HN2", "BH1", "HNE", "X-HN12"):
        assert orientation_from_label(code) is None, code
    assert orientation_from_label("HNZ").direction_enu == (0.0, 0.0, 1.0)
    assert orientation_from_label("ELC180").direction_enu == (0.0, -1.0, 0.0)
    assert orientation_from_label("7").direction_enu == horizontal(7.0).direction_enu
    a = RNG.standard_normal((N, 3))
    with pytest.raises(RecordError, match="cannot tell the direction of component 'HN1'"):
        GroundMotion.from_records([record("HN1", a[:, 0]), record("HN2", a[:, 1]),
                                   record("HNZ", a[:, 2])])


def test_component_directions_must_be_perpendicular():
    """Directions more than 10° from perpendicular are refused, naming the two records and
    their angle (horizontals 1° apart had been resolved with up to 80 times the motion);
    80° apart is accepted and resolved exactly."""
    a = RNG.standard_normal((N, 3))
    recs = [record(c, a[:, i]) for i, c in enumerate(("c0", "c1", "c2"))]
    with pytest.raises(RecordError, match=r"1° from that of X\.AT2.*perpendicular"):
        GroundMotion.from_records(recs, orientations=[horizontal(1.0), horizontal(2.0),
                                                      vertical("up")])
    with pytest.raises(RecordError, match="perpendicular"):
        GroundMotion.from_records(recs, orientations=[horizontal(0.0), horizontal(60.0),
                                                      vertical("up")])
    dirs = [horizontal(0.0), horizontal(80.0), vertical("up")]
    truth = RNG.standard_normal((N, 3))
    skewed = [record(f"c{i}", truth @ np.array(d.direction_enu)) for i, d in enumerate(dirs)]
    motion = GroundMotion.from_records(skewed, orientations=dirs)
    np.testing.assert_allclose(motion.acceleration_enu, truth, atol=1e-12)


def test_090_180_dwn_map_to_east_minus_north_minus_up():
    """With ESO090, ESO180, ESODWN the motion is (a090, −a180, −aDWN) exactly."""
    a = RNG.standard_normal((N, 3))
    motion = GroundMotion.from_records(
        [record("90", a[:, 0]), record("180", a[:, 1]), record("DWN", a[:, 2])]
    )
    np.testing.assert_allclose(motion.acceleration_enu, a * [1, -1, -1], atol=1e-15)
    assert not motion.synthetic
    assert motion.sources == ("X.AT2", "X.AT2", "X.AT2")


def test_rotated_horizontals_with_explicit_azimuths_recover_east_north():
    """Two horizontals recorded at azimuths 30° and 120° are projections d_i·a of the true
    (east, north); solving the 3×3 system recovers them to round-off (1e-12)."""
    truth = RNG.standard_normal((N, 3))
    dirs = [horizontal(30.0), horizontal(120.0), vertical("up")]
    recs = [record(f"c{i}", truth @ np.array(d.direction_enu)) for i, d in enumerate(dirs)]
    motion = GroundMotion.from_records(recs, orientations=dirs)
    np.testing.assert_allclose(motion.acceleration_enu, truth, atol=1e-12)


def test_unknown_orientation_and_different_dt_are_refused():
    a = np.zeros(N)
    with pytest.raises(RecordError, match="direction"):
        GroundMotion.from_records([record("90", a), record("180", a), record("radial", a)])
    other = AccelerationRecord(Path("B.AT2"), "t", "e", "DWN", 0.02, a, "NGA-West2")
    with pytest.raises(RecordError, match="DT"):
        GroundMotion.from_records([record("90", a), record("180", a), other])


def test_components_of_different_recordings_are_refused():
    """The mainshock's 090 with the aftershock's 180 and DWN (the same station and day, the
    events Managua Nicaragua-01 and -02): refused, naming the file and both recordings (they
    had run as one motion under the first one's name); the three of one recording pass."""
    a = np.zeros(N)

    def peer(event: str, component: str, stem: str) -> AccelerationRecord:
        return AccelerationRecord(Path(f"{stem}.AT2"), "t",
                                  f"{event}, 12/23/1972, Managua ESSO, {component}",
                                  component, DT, a, "NGA-West2")

    main, after = "Managua Nicaragua-01", "Managua Nicaragua-02"
    with pytest.raises(RecordError, match=r"RSN96_B-ESO180\.AT2, line 2: component of another "
                                          r"recording: 'Managua Nicaragua-02, 12/23/1972, "
                                          r"Managua ESSO', not 'Managua Nicaragua-01"):
        GroundMotion.from_records([peer(main, "90", "RSN95_A-ESO090"),
                                   peer(after, "180", "RSN96_B-ESO180"),
                                   peer(after, "DWN", "RSN96_B-ESODWN")])
    motion = GroundMotion.from_records([peer(after, c, f"RSN96_B-ESO{c}")
                                        for c in ("090", "180", "DWN")])
    assert motion.npts == N


def test_components_of_different_length_are_zero_padded():
    """9577 vs 9578 points in RSN96: the shorter component is padded with zeros at the end."""
    motion = GroundMotion.from_records(
        [record("90", np.ones(N - 1)), record("180", np.ones(N)), record("UP", np.ones(N))]
    )
    assert motion.npts == N
    assert motion.acceleration_enu[-1, 0] == 0.0


def make_motion(start: float = 0.0) -> GroundMotion:
    a = RNG.standard_normal((N, 3))
    return GroundMotion(DT, a, "test", ("a", "b", "c"), start_time_s=start)


def test_sample_interpolates_linearly_and_is_zero_outside_the_record():
    """At the grid points the samples are returned exactly; between them the value is the
    linear interpolation (checked against numpy.interp); zero before the start time and
    after the last sample."""
    motion = make_motion(start=1.5)
    grid = motion.times_s
    np.testing.assert_allclose(motion.sample(grid), motion.acceleration_enu, atol=1e-12)
    times = np.linspace(0.0, 1.5 + N * DT + 1.0, 997)
    got = motion.sample(times)
    for i in range(3):
        expected = np.interp(times, grid, motion.acceleration_enu[:, i], left=0.0, right=0.0)
        np.testing.assert_allclose(got[:, i], expected, atol=1e-12)
    assert np.all(motion.sample(np.array([0.0, 1.49, 1.5 + N * DT + 0.1]))[[0, 2]] == 0.0)
    np.testing.assert_allclose(motion.acceleration(times[500]), got[500], atol=0)


def test_acceleration_at_one_time_is_the_vectorised_sample_bit_for_bit():
    """The scalar path the solvers call every step against :meth:`sample`: inside, on the
    grid, at both ends (within the 1e-9 round-off allowance) and outside the record."""
    motion = make_motion(start=1.5)
    end = 1.5 + (N - 1) * DT
    times = np.concatenate([np.linspace(0.0, end + 1.0, 2001), motion.times_s[:50],
                            [1.5, 1.5 - 1e-12, 1.5 - 1e-6, end, end + 1e-12, end + 1e-6]])
    expected = motion.sample(times)
    got = np.array([motion.acceleration(t) for t in times])
    assert np.array_equal(got, expected)
    assert np.any(got != 0.0) and np.all(got[-1] == 0.0)


def test_processing_returns_new_motions_and_keeps_the_label():
    """Scaling multiplies every sample; start time shifts the evaluation; resampling to the
    same grid is the identity; the original is unchanged (samples are read-only)."""
    motion = make_motion()
    scaled = motion.scaled(2.5).starting_at(0.7)
    np.testing.assert_allclose(scaled.acceleration_enu, 2.5 * motion.acceleration_enu)
    np.testing.assert_allclose(
        scaled.acceleration(0.7 + 0.123), 2.5 * motion.acceleration(0.123), atol=1e-12
    )
    assert scaled.scale == 2.5 and len(scaled.processing_log) == 1
    same = motion.resampled(DT)
    np.testing.assert_allclose(same.acceleration_enu, motion.acceleration_enu, atol=1e-12)
    with pytest.raises(ValueError):
        motion.acceleration_enu[0, 0] = 1.0


def test_bridge_axes_of_a_motion():
    """On a line heading East the longitudinal axis is East and the left axis North."""
    motion = make_motion()
    np.testing.assert_allclose(
        motion.on_bridge_axes(np.pi / 2), motion.acceleration_enu, atol=1e-12
    )


def test_coordinates_and_phrases_are_not_component_codes():
    """A line 2 of latitude/longitude ends in a number that is not an azimuth."""
    assert orientation_from_label("-86.25") is None
    assert orientation_from_label("Managua ESSO") is None
    assert orientation_from_label("ESO360").direction_enu == (0.0, 1.0, 0.0)
    assert orientation_from_label("ESO400") is None


def test_motion_survives_pickle_and_carries_its_metadata():
    """Slaves and the monolithic solver copy models holding a motion: pickling keeps the
    samples bit for bit; the metadata names the label, flag, sources and processing."""
    import pickle

    motion = make_motion(start=0.5).scaled(2.0)
    copy = pickle.loads(pickle.dumps(motion))
    np.testing.assert_array_equal(copy.acceleration_enu, motion.acceleration_enu)
    meta = copy.metadata()
    assert meta["synthetic"] is False and meta["scale"] == 2.0
    assert meta["start_time_s"] == 0.5 and meta["processing"] == ["scaled by 2"]
    assert meta["sources"] == ["a", "b", "c"]


def test_sample_on_bridge_axes_matches_projection_of_samples():
    """Sampling then projecting equals projecting the grid then sampling (both linear)."""
    motion = make_motion()
    times = np.linspace(0.0, 3.0, 71)
    psi = 0.8
    projected = GroundMotion(DT, motion.on_bridge_axes(psi), "p", ("a", "b", "c"))
    np.testing.assert_allclose(
        motion.sample_on_bridge_axes(times, psi), projected.sample(times), atol=1e-12
    )
