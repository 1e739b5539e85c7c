"""From scenario settings to a ground motion: file lookup, processing order, labelling."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import RecordError
from cosim.ground_motion.builder import load_ground_motion, resolve_record_path
from cosim.ground_motion.synthetic import default_motion


def test_default_is_the_embedded_synthetic_record():
    motion = load_ground_motion()
    assert motion.synthetic and "SYNTHETIC" in motion.metadata()["label"]
    np.testing.assert_array_equal(motion.acceleration_enu, default_motion().acceleration_enu)


def test_scale_and_start_time_are_applied():
    """Scaling by 0.5 halves the samples; the motion at t_eq + τ equals the unscaled motion
    at τ times 0.5 (exact: the same interpolation weights)."""
    base = default_motion()
    motion = load_ground_motion(scale=0.5, start_time_s=3.11)
    times = np.array([0.5, 1.234, 4.0])
    np.testing.assert_allclose(motion.sample(times + 3.11), 0.5 * base.sample(times), atol=1e-12)
    assert np.all(motion.sample(np.array([0.0, 3.0])) == 0.0)


def test_component_factors_turn_or_drop_components():
    """component_scale (1, 0, −1) on top of scale 2: east doubled, north left out, up
    doubled with its sign turned (exact products); the label and the metadata say so, and
    a second application composes with the first."""
    base = default_motion()
    motion = load_ground_motion(scale=2.0, component_scale=(1.0, 0.0, -1.0))
    np.testing.assert_array_equal(motion.acceleration_enu,
                                  base.acceleration_enu * np.array([2.0, 0.0, -2.0]))
    assert motion.display_label.endswith(", scaled ×2, components ×(1, 0, -1)")
    assert motion.metadata()["component_scale"] == [1.0, 0.0, -1.0]
    back = motion.scaled_components((1.0, 1.0, -1.0))
    assert back.component_scale == (1.0, 0.0, 1.0)
    assert load_ground_motion(component_scale=(1.0, 1.0, 1.0)).display_label == (
        base.display_label)
    for bad in ((1.0, 1.0), (1.0, float("nan"), 1.0)):
        with pytest.raises(ValueError, match="three finite numbers"):
            base.scaled_components(bad)


def test_resampling_to_the_macro_step():
    """Resampled to 0.002 s by linear interpolation the grid values equal the original
    motion's linear interpolant at those times (to round-off)."""
    motion = load_ground_motion(step_s=0.002)
    assert motion.dt_s == 0.002
    times = np.arange(motion.npts) * 0.002
    np.testing.assert_allclose(motion.acceleration_enu, default_motion().sample(times), atol=1e-12)


def test_missing_file_names_the_places_tried(tmp_path):
    with pytest.raises(RecordError, match="not found"):
        resolve_record_path("NO_SUCH_RECORD.AT2", tmp_path)
    with pytest.raises(RecordError, match="three component files"):
        load_ground_motion("files", ["a.AT2"])


def test_shared_records_by_bare_name(managua_dir):
    """PEER file names are found in the shared folder; the motion is not synthetic."""
    names = [f"RSN96_MANAGUA_B-ESO{c}.AT2" for c in ("090", "180", "DWN")]
    motion = load_ground_motion("files", names, band_hz=(0.1, 25.0))
    assert not motion.synthetic and motion.sources == tuple(names)
    assert resolve_record_path(names[0]) == managua_dir / names[0]
