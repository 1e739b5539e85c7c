"""The predictor of the monolithic contact solve: the polynomial through the last converged
forces, its history across changes of the step size, and a converged solution that does not
depend on it beyond the tolerance."""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import numpy as np
import pytest

import cosim.monolithic.system as system_module
from cosim.monolithic.system import predicted_forces
from cosim.monolithic.train_setup import TrainOnBridge

STEPS = (5e-3,) * 8 + (2.5e-3,) * 3
"""Eight steps of 5 ms (the second wheelset comes onto the deck at 0.0525 s), then three of
2.5 ms (a change of h)."""


def _shake(t: float) -> np.ndarray:
    """A smooth made-up ground acceleration (east, north, up) [m/s²]."""
    return np.array([1.2 * np.sin(9.0 * t), -0.8 * np.cos(14.0 * t), 0.5 * np.sin(30.0 * t)])


def _run(order: int, monkeypatch) -> list:
    """Two vehicles on the curved paper bridge, the first wheelset on the deck at t = 0, with
    ``order`` earlier forces kept; the (state, outputs) after each step of STEPS."""
    monkeypatch.setattr(system_module, "PREDICTOR_ORDER", order)
    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic()
    state = system.initial_state()
    history = []
    for h in STEPS:
        state, out = system.step(state, h)
        history.append((state, out))
    return system, history


@pytest.fixture(scope="module")
def state():
    """A converged state of the test scenario after one step (its forces the predictor's
    newest point)."""
    system = TrainOnBridge(s_front0=3.0, ground_acc=_shake).monolithic()
    state, _ = system.step(system.initial_state(), 5e-3)
    return state


def test_predictor_is_exact_for_forces_quadratic_in_time(state):
    """Forces F(t) = A + B·t + C·t² at t, t − h, t − 2h extrapolate to F(t + h) exactly (to
    round-off: 1e-12 of the forces), with two earlier forces; with one, the linear
    extrapolation 2F(t) − F(t − h); without, or after a change of h, F(t)."""
    rng = np.random.default_rng(5)
    shape = state.forces.shape
    a, b, c = (rng.normal(0.0, s, shape) for s in (7e4, 2e5, 4e6))
    h, t = 5e-3, state.t

    def force(x):
        return a + b * x + c * x**2

    quad = replace(state, forces=force(t), force_history=(force(t - h), force(t - 2 * h)))
    scale = np.abs(force(t + h)).max()
    np.testing.assert_allclose(predicted_forces(quad, h), force(t + h), rtol=0,
                               atol=1e-12 * scale)
    linear = replace(quad, force_history=(force(t - h),))
    np.testing.assert_allclose(predicted_forces(linear, h), 2 * force(t) - force(t - h),
                               rtol=0, atol=1e-12 * scale)
    assert predicted_forces(replace(quad, force_history=()), h) is quad.forces
    assert predicted_forces(quad, h / 2) is quad.forces


def test_history_holds_forces_one_step_apart_and_restarts_when_h_changes(monkeypatch):
    """Each state keeps the forces of the steps before it, newest first, at most two, and
    only those of steps of its own size: one after the first step and after the change of h,
    then two."""
    _, history = _run(2, monkeypatch)
    lengths = [len(s.force_history) for s, _ in history]
    change = STEPS.index(2.5e-3)
    assert lengths == [1] + [2] * (change - 1) + [1] + [2] * (len(STEPS) - change - 1)
    for (before, _), (after, _) in pairwise(history):
        assert after.force_history[0] is before.forces
        if after.h == before.h:
            assert after.force_history[1] is before.force_history[0]


def test_converged_solution_does_not_depend_on_the_predictor(monkeypatch):
    """With the quadratic predictor and with the last forces alone, every step converges to
    the same forces within the tolerance: 1e-10 of the largest static wheel load, times 10
    for the vehicle steps' own convergence, over the steps of both step sizes."""
    system, quadratic = _run(2, monkeypatch)
    _, constant = _run(0, monkeypatch)
    bound = 10 * system.tolerance * system.force_scale
    for (s_quad, _), (s_const, _) in zip(quadratic, constant, strict=True):
        np.testing.assert_allclose(s_quad.forces, s_const.forces, rtol=0, atol=bound)
        assert s_const.force_history == ()
