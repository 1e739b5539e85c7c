"""The monolithic solver steps its vehicles in one call (``vehicle_fmu.batch``): the same
run, bit for bit, as with every vehicle stepped by its own ``VehicleModel.step``."""

from __future__ import annotations

import numpy as np

from cosim.monolithic.train_setup import TrainOnBridge

STEPS = (5e-3,) * 16 + (2.5e-3,) * 4  # wheels come onto the bridge, then h changes


def _shake(t: float) -> np.ndarray:
    return np.array([1.2 * np.sin(9.0 * t), -0.8 * np.cos(14.0 * t), 0.5 * np.sin(30.0 * t)])


def _run(batched: bool) -> list:
    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic()
    assert system.batch is not None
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


def test_the_batch_steps_a_vehicle_off_the_bridge_once_per_step(monkeypatch):
    """Vehicle 2 stays on the approach for the first steps (rail motion zero whatever the
    forces): each batched call after a step's first leaves it out, while vehicle 1 on the
    deck is stepped in every call."""
    from vehicle_fmu.batch import VehicleBatch

    system = TrainOnBridge(s_front0=20.0, ground_acc=_shake).monolithic()
    masks = []
    step = VehicleBatch.step

    def recorded(batch, states, h, rails, acc, stepped=None, previous=None, **options):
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
    """A replaced ``VehicleModel.step`` (a test injecting a failure), one replaced on an
    instance, or a subclass's own step that does not declare ``batch_reproduces_step`` is
    not what the batch computes: the solver then calls the vehicles' steps."""
    from vehicle_fmu.model import VehicleModel

    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic()
    batch = system.batch
    assert batch.reproduces_steps()
    with monkeypatch.context() as patch:
        patch.setattr(VehicleModel, "step", lambda *a, **k: VehicleModel.step(*a, **k))
        assert not batch.reproduces_steps()
    assert batch.reproduces_steps()
    with monkeypatch.context() as patch:
        patch.setattr(system.vehicles[0], "step", system.vehicles[0].step, raising=False)
        assert not batch.reproduces_steps()

    class Renamed(type(system.vehicles[0])):
        def step(self, *args, **kwargs):
            return super().step(*args, **kwargs)

    first = system.vehicles[0]
    with monkeypatch.context() as patch:
        patch.setattr(first, "__class__", Renamed)
        assert not batch.reproduces_steps()
        patch.setattr(Renamed, "batch_reproduces_step", True, raising=False)
        assert batch.reproduces_steps()
