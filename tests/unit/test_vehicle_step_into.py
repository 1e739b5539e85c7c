"""``VehicleModel.step_into``: the step of ``VehicleModel.step`` from packed rail rows, its
outputs written into the caller's arrays (the vehicle FMU's buffers), the same bit for bit.

Checked against ``step`` itself (an independent path: the rail motion through
``RailKinematics``, the outputs through ``WheelForces`` and
``wheelset_lateral_position``) on the three vehicles of the batch tests (rigid and Hertz
contact), with wheels on and off the bridge, the rail under the first wheel falling away,
warm repeats, the NumPy model, and a failed step.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.unit.vehicle_step_support import fleet_rails, three_vehicles
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleStepError

H = 5e-3
ACC = np.array([0.4, -0.3, 0.2])
MASKS = {"all": np.ones(8, bool), "mixed": np.arange(8) >= 3, "none": np.zeros(8, bool)}


def _reference(model, state, rows, on, **options):
    """``step`` under the rows of the wheels ``on`` (zeros elsewhere), and its outputs."""
    rail = RailKinematics.of_packed(np.where(on[:, None], rows, 0.0))
    new, wheel = model.step(state, H, rail, ACC, **options)
    return new, wheel.force, wheel.floor_acceleration, model.wheelset_lateral_position(new,
                                                                                        rail)


def _into(model, state, rows, on, **options):
    """``step_into`` with the off-bridge rows poisoned (NaN: they must not be read) and the
    force output a strided view, as the FMU's buffer columns are."""
    rails = np.where(on[:, None], rows, np.nan)
    out = np.full((8, 6), -7.0)
    floor = np.full((model._kernel_data["floor_arms"].shape[0], 2), -7.0)
    offset = np.full(4, -7.0)
    new = model.step_into(state, H, rails, on, ACC, out[:, 3:], floor, offset, **options)
    assert np.all(out[:, :3] == -7.0)  # the other columns left alone
    return new, out[:, 3:], floor, offset


def _assert_same(got, want):
    new, *outputs = got
    ref_state, *ref_outputs = want
    for name in ("q", "qd", "qdd", "normal_force", "q_prev", "qd_prev", "contact_lost_at"):
        np.testing.assert_array_equal(getattr(new, name), getattr(ref_state, name),
                                      err_msg=name, strict=True)
    for name in ("t", "h_prev", "t0", "k"):
        assert getattr(new, name) == getattr(ref_state, name), name
    for name, a, b in zip(("force", "floor", "wheelset"), outputs, ref_outputs, strict=True):
        np.testing.assert_array_equal(a, b, err_msg=name)


@pytest.mark.parametrize("mask", sorted(MASKS))
@pytest.mark.parametrize("m", [0, 2])  # rigid contact; Hertz contact
def test_step_into_is_bitwise_the_step(m, mask):
    """Steps through the fall of the rail under the first wheel (rigid: vehicle 0), each
    from the same state for both methods, give the same state and outputs bit for bit."""
    model = three_vehicles()[m]
    on = MASKS[mask]
    state = model.equilibrium_state()
    for n in range(1, 16):
        rows = fleet_rails(n * H, n, 0)[8 * m:8 * m + 8]
        want = _reference(model, state, rows, on)
        got = _into(model, state, rows, on)
        _assert_same(got, want)
        state = want[0]


def test_warm_step_into_is_bitwise_the_warm_step():
    """A repeated warm step (the last solution and factors) takes the same path in both
    methods: two models with the same history (the same instants seen: a uniform track's
    instant arguments are those of the first like instant, ``NOTES.md``), one stepped by
    each."""
    a, b = three_vehicles()[0], three_vehicles()[0]
    state = a.equilibrium_state()
    b.equilibrium_state()
    on = MASKS["all"]
    for n in range(1, 6):
        first = fleet_rails(n * H, n, 0)[:8]
        want = _reference(a, state, first, on)
        _assert_same(_into(b, state, first, on), want)
        for variant in (1, 2):  # coupling iterations: nearby rail motions, warm
            rows = fleet_rails(n * H, n, variant)[:8]
            _assert_same(_into(b, state, rows, on, warm=True),
                         _reference(a, state, rows, on, warm=True))
        state = want[0]


def test_step_into_of_the_numpy_model_is_its_step():
    """A model without the compiled kernel gives its own step's values."""
    model = three_vehicles()[1]
    model.compiled = False
    state = model.equilibrium_state()
    on = MASKS["mixed"]
    for n in range(1, 4):
        rows = fleet_rails(n * H, n, 0)[8:16]
        want = _reference(model, state, rows, on)
        _assert_same(_into(model, state, rows, on), want)
        state = want[0]


def test_a_failed_step_into_raises_and_writes_nothing():
    """A step whose Newton iteration does not converge raises VehicleStepError and leaves
    the output arrays as they were; a step size that is not positive is refused."""
    model = three_vehicles()[0]
    state = model.equilibrium_state()
    rows = fleet_rails(H, 1, 0)[:8]
    on = MASKS["all"]
    out, floor, offset = np.full((8, 3), -7.0), np.full((3, 2), -7.0), np.full(4, -7.0)
    with pytest.raises(VehicleStepError):
        model.step_into(state, H, rows, on, ACC, out, floor, offset, max_iter=1)
    assert np.all(out == -7.0) and np.all(floor == -7.0) and np.all(offset == -7.0)
    with pytest.raises(ValueError, match="positive"):
        model.step_into(state, 0.0, rows, on, ACC, out, floor, offset)
