"""``VehicleModel.step_into``: the step of ``VehicleModel.step`` from packed rail rows, its
outputs written into the caller's arrays (the vehicle FMU's buffers), the same bit for bit.

Checked against ``step`` itself (an independent path: the rail motion through
``RailKinematics``, the outputs through ``WheelForces`` and
``wheelset_lateral_position``) on the three vehicles of the batch tests (rigid and Hertz
contact), with wheels on and off the bridge, the rail under the first wheel falling away,
warm repeats, the NumPy model, and a failed step.
"""

from __future__ import annotations

import inspect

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


def _same_bits(a, b) -> bool:
    """Equal dtype, shape and bytes (−0.0 differs from 0.0, a NaN from another NaN)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and np.ascontiguousarray(
        a).tobytes() == np.ascontiguousarray(b).tobytes()


def _assert_same(got, want):
    new, *outputs = got
    ref_state, *ref_outputs = want
    for name in ("q", "qd", "qdd", "normal_force", "q_prev", "qd_prev", "contact_lost_at"):
        assert _same_bits(getattr(new, name), getattr(ref_state, name)), name
    for name in ("t", "h_prev", "t0", "k"):
        assert getattr(new, name) == getattr(ref_state, name), name
        assert type(getattr(new, name)) is type(getattr(ref_state, name)), name
    for name, a, b in zip(("force", "floor", "wheelset"), outputs, ref_outputs, strict=True):
        assert _same_bits(a, b), name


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


def test_a_warm_attempt_that_fails_is_taken_again_from_scratch(monkeypatch):
    """A warm step whose kept factors do not serve (the kernel's warm call made to fail
    here) is taken again from scratch: the result is that of the step from scratch, bit
    for bit, and the kernel saw a warm call, then one from scratch."""
    from vehicle_fmu import model as vehicle_model

    model, reference = three_vehicles()[0], three_vehicles()[0]
    state = model.equilibrium_state()
    reference.equilibrium_state()
    on = MASKS["all"]
    rows = fleet_rails(H, 1, 0)[:8]
    _into(model, state, rows, on)
    kernel = vehicle_model.bdf2_step_into
    names = list(inspect.signature(kernel.py_func).parameters)
    reuse_at, max_iter_at = names.index("reuse"), names.index("max_iter")
    calls = []

    def failing_warm(*args):
        calls.append(bool(args[reuse_at]))
        if args[reuse_at]:  # max_iter 0: no iteration, not converged
            args = (*args[:max_iter_at], 0, *args[max_iter_at + 1:])
        return kernel(*args)

    monkeypatch.setattr(vehicle_model, "bdf2_step_into", failing_warm)
    rows = fleet_rails(H, 1, 1)[:8]
    _assert_same(_into(model, state, rows, on, warm=True), _reference(reference, state, rows, on))
    assert calls == [True, False]


def test_a_replaced_step_is_what_step_into_takes(monkeypatch):
    """A ``step`` replaced on the class (a test injecting a failure), on the instance or in
    a subclass, or a compiled path replaced in the module, is the step ``step_into`` takes:
    the failure reaches its caller, the vehicle FMU."""
    from vehicle_fmu import model as vehicle_model
    from vehicle_fmu.model import VehicleModel

    model = three_vehicles()[0]
    state = model.equilibrium_state()
    on = MASKS["all"]
    rows = fleet_rails(H, 1, 0)[:8]

    def failing(self, *args, **kwargs):
        raise VehicleStepError(0.0, "injected", 1.0)

    with monkeypatch.context() as patch:
        patch.setattr(VehicleModel, "step", failing)
        with pytest.raises(VehicleStepError, match="injected"):
            _into(model, state, rows, on)
    with monkeypatch.context() as patch:
        patch.setattr(model, "step", failing.__get__(model), raising=False)
        with pytest.raises(VehicleStepError, match="injected"):
            _into(model, state, rows, on)

    class Failing(VehicleModel):
        step = failing

    with monkeypatch.context() as patch:
        patch.setattr(model, "__class__", Failing)
        with pytest.raises(VehicleStepError, match="injected"):
            _into(model, state, rows, on)
    with monkeypatch.context() as patch:  # the kernel of step replaced: step takes it
        patch.setattr(vehicle_model, "bdf2_step", lambda *a: failing(None))
        with pytest.raises(VehicleStepError, match="injected"):
            _into(model, state, rows, on)
    _assert_same(_into(model, state, rows, on), _reference(model, state, rows, on))


@pytest.mark.parametrize("wrong", ["rails", "on_rails", "ground", "force", "floor", "offset",
                                   "dtype", "read-only"])
def test_arrays_of_other_shapes_are_refused(wrong):
    """The compiled call checks no index: arrays of other shapes, outputs not float64 or
    not writeable are refused with a ValueError naming them, and nothing is written."""
    model = three_vehicles()[0]
    state = model.equilibrium_state()
    arrays = {"rails": fleet_rails(H, 1, 0)[:8], "on_rails": MASKS["all"], "ground": ACC,
              "force": np.full((8, 3), -7.0), "floor": np.full((3, 2), -7.0),
              "offset": np.full(4, -7.0)}
    bad = {"rails": np.zeros((7, 8)), "on_rails": np.ones(9, bool), "ground": np.zeros(2),
           "force": np.zeros((8, 2)), "floor": np.zeros((2, 2)), "offset": np.zeros(5),
           "dtype": np.zeros(4, dtype=np.float32)}
    outputs = {name: arrays[name] for name in ("force", "floor", "offset")}
    if wrong == "read-only":
        arrays["offset"].flags.writeable = False
    else:
        arrays["offset" if wrong == "dtype" else wrong] = bad[wrong]
    with pytest.raises(ValueError, match="step_into"):
        model.step_into(state, H, *arrays.values())
    for output in outputs.values():
        assert np.all(output == -7.0)
