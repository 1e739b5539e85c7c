"""The monolithic solver steps its vehicles in one call (``vehicle_fmu.batch``): the same
run, bit for bit, as with every vehicle stepped by its own ``VehicleModel.step``; at
tolerances from ``WARM_STEP_TOLERANCE`` up, with a step's evaluations after its first warm,
the same run to within the tolerance."""

from __future__ import annotations

import numpy as np

from cosim.monolithic.train_setup import TrainOnBridge
from vehicle_fmu.model import WARM_STEP_TOLERANCE

STEPS = (5e-3,) * 16 + (2.5e-3,) * 4  # wheels come onto the bridge, then h changes


def _shake(t: float) -> np.ndarray:
    return np.array([1.2 * np.sin(9.0 * t), -0.8 * np.cos(14.0 * t), 0.5 * np.sin(30.0 * t)])


def _run(batched: bool, tolerance: float = 1e-10) -> list:
    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic(tolerance)
    assert system.batch is not None
    assert system.warm_steps == (tolerance >= WARM_STEP_TOLERANCE)
    if not batched:
        system.batch = None
    state, history = system.initial_state(), []
    for h in STEPS:
        state, out = system.step(state, h)
        history.append((state, out))
    return history


def test_batched_vehicle_steps_give_the_run_of_single_steps_bit_for_bit():
    """Every state array, wheel force and index, the bridge state, the iteration counts
    and the residuals of twenty steps (a wheelset coming onto the deck, a change of h)."""
    for (s_a, o_a), (s_b, o_b) in zip(_run(True), _run(False), strict=True):
        assert (o_a.iterations, o_a.residual, o_a.jacobian_updates) == (
            o_b.iterations, o_b.residual, o_b.jacobian_updates)
        np.testing.assert_array_equal(s_a.bridge.u, s_b.bridge.u, strict=True)
        np.testing.assert_array_equal(s_a.forces, s_b.forces, strict=True)
        for v_a, v_b in zip(s_a.vehicles, s_b.vehicles, strict=True):
            for name in ("q", "qd", "qdd", "normal_force", "q_prev", "contact_lost_at"):
                np.testing.assert_array_equal(getattr(v_a, name), getattr(v_b, name),
                                              strict=True)
            assert (v_a.t, v_a.t0, v_a.k, v_a.h_prev) == (v_b.t, v_b.t0, v_b.k, v_b.h_prev)
        for w_a, w_b in zip(o_a.vehicles, o_b.vehicles, strict=True):
            for name in ("force", "vertical_load", "lateral_force", "offload_factor",
                         "in_contact", "creepage", "floor_acceleration"):
                np.testing.assert_array_equal(getattr(w_a.forces, name),
                                              getattr(w_b.forces, name), strict=True)


def test_warm_batched_steps_give_the_run_to_within_the_contact_tolerance(monkeypatch):
    """At tolerance 1e-5 the batch steps a step's second and later evaluations warm; the run
    converges in every step and its wheel forces agree with those of the run of single steps
    from scratch to the tolerance (of the largest static wheel load), which is what the
    residual test guarantees of each: the warm steps' own scatter (below 2e-7 of the force
    scale, ``WARM_STEP_TOLERANCE``) is far below it."""
    from vehicle_fmu.batch import VehicleBatch

    tolerance, warm = 1e-5, []
    step = VehicleBatch.step

    def recorded(batch, *args, **options):
        if len(batch.vehicles) > 1:  # the train's batch, not a sensitivity's steps
            warm.append(options.get("warm", False))
        return step(batch, *args, **options)

    monkeypatch.setattr(VehicleBatch, "step", recorded)
    warm_run = _run(True, tolerance)
    assert any(warm) and all(warm)
    scale = TrainOnBridge(s_front0=3.0).monolithic().force_scale
    for (s_a, o_a), (s_b, o_b) in zip(warm_run, _run(False, tolerance), strict=True):
        assert o_a.residual <= tolerance and o_b.residual <= tolerance
        np.testing.assert_allclose(s_a.forces, s_b.forces, rtol=0, atol=tolerance * scale)


def test_the_batch_steps_a_vehicle_off_the_bridge_once_per_step(monkeypatch):
    """Vehicle 2 stays on the approach for the first steps (rail motion zero whatever the
    forces): each batched call after a step's first leaves it out, while vehicle 1 on the
    deck is stepped in every call."""
    from vehicle_fmu.batch import VehicleBatch

    system = TrainOnBridge(s_front0=20.0, ground_acc=_shake).monolithic()
    masks = []
    step = VehicleBatch.step

    def recorded(batch, states, h, rails, acc, stepped=None, previous=None, **options):
        if batch is system.batch:  # not a sensitivity's steps (the vehicle alone)
            masks.append(np.ones(2, bool) if stepped is None else np.asarray(stepped).copy())
        return step(batch, states, h, rails, acc, stepped, previous, **options)

    monkeypatch.setattr(VehicleBatch, "step", recorded)
    state, iterations = system.initial_state(), 0
    for _ in range(4):
        state, out = system.step(state, 5e-3)
        assert not out.vehicles[1].points.active.any()
        iterations += out.iterations
    counts = np.sum(masks, axis=0)
    assert iterations > 4 and len(masks) == iterations
    assert counts[0] == iterations and counts[1] == 4


def test_vehicles_whose_step_was_replaced_are_stepped_one_by_one(monkeypatch):
    """What the batch does not compute is not batched: a replaced ``VehicleModel.step`` (a
    test injecting a failure) or compiled path, a step replaced on an instance, a subclass's
    own step unless recorded by ``reproduces_model_step`` (and then only while it is the
    recorded function), a subclass's own compiled path, a model set to its NumPy step. The
    study's ``VehicleInstance`` (which renames errors) is batched."""
    from cosim.study.monolithic_backend import VehicleInstance
    from vehicle_fmu.batch import reproduces_model_step
    from vehicle_fmu.model import COMPILED_METHODS, VehicleModel

    assert {"_uniform_instant", "_uniform_fixed", "body_arc_lengths"} <= set(COMPILED_METHODS)
    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic()
    batch, first = system.batch, system.vehicles[0]
    assert batch.reproduces_steps()
    for name in COMPILED_METHODS:  # with those of the batch's instants (_uniform_fixed...)
        with monkeypatch.context() as patch:
            patch.setattr(VehicleModel, name, getattr(VehicleModel, name))
            patch.setattr(VehicleModel, name, lambda *a, **k: None)
            assert not batch.reproduces_steps(), name
        with monkeypatch.context() as patch:
            patch.setattr(first, name, getattr(first, name), raising=False)
            assert not batch.reproduces_steps(), name
    assert batch.reproduces_steps()

    class Wrapped(VehicleModel):
        def step(self, *args, **kwargs):
            return super().step(*args, **kwargs)

    class OwnPath(VehicleModel):
        def _step_compiled(self, *args, **kwargs):
            return super()._step_compiled(*args, **kwargs)

    with monkeypatch.context() as patch:
        patch.setattr(first, "__class__", Wrapped)
        assert not batch.reproduces_steps()
        reproduces_model_step(Wrapped)
        assert batch.reproduces_steps()
        patch.setattr(Wrapped, "step", lambda self, *a, **k: None)
        assert not batch.reproduces_steps()
        patch.setattr(first, "__class__", OwnPath)
        assert not batch.reproduces_steps()
        patch.setattr(first, "__class__", VehicleInstance)
        assert batch.reproduces_steps()
        patch.setattr(VehicleInstance, "step", lambda self, *a, **k: None)
        assert not batch.reproduces_steps()
    with monkeypatch.context() as patch:
        patch.setattr(first, "compiled", False)
        assert not batch.reproduces_steps()
    assert batch.reproduces_steps()


def test_a_step_replaced_before_the_batch_module_is_imported_is_seen(monkeypatch):
    """The compiled path is recorded with the model class, so a replacement made before
    ``vehicle_fmu.batch`` is first imported (a fault test that is the first to run a
    monolithic case) is seen too; so are replaced module functions of the path and a
    subclass's own step further down the method resolution order."""
    import subprocess
    import sys

    probe = (
        "from vehicle_fmu.model import VehicleModel\n"
        "real = VehicleModel.step\n"
        "VehicleModel.step = lambda self, *a, **k: real(self, *a, **k)\n"
        "from cosim.monolithic.train_setup import TrainOnBridge\n"
        "system = TrainOnBridge(s_front0=3.0).monolithic()\n"
        "print(system.batch.reproduces_steps())\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "False"

    from cosim.study.monolithic_backend import VehicleInstance
    from vehicle_fmu import model
    from vehicle_fmu.model import VehicleModel

    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic()
    batch, first = system.batch, system.vehicles[0]
    for name in ("bdf2_step", "step_time"):
        with monkeypatch.context() as patch:
            patch.setattr(model, name, lambda *a, **k: None)
            assert not batch.reproduces_steps(), name

    class Other(VehicleModel):
        def step(self, *args, **kwargs):
            return super().step(*args, **kwargs)

    class Diamond(VehicleInstance, Other):
        pass

    with monkeypatch.context() as patch:
        patch.setattr(first, "__class__", Diamond)
        assert not batch.reproduces_steps()
    assert batch.reproduces_steps()
