"""The compiled Newton kernel (``vehicle_fmu.newton_kernel``) against the NumPy formulation of
the same step (``VehicleModel._newton_numpy``).

Both evaluate the same residual and Jacobian in a different summation order, so they agree
to round-off: after 120 steps of the coupled-like case (curved canted track, moving rails
reaching the wheels one by one, three-component ground motion, a change of step size) the
largest difference of coordinates, velocities, normal forces and wheel forces, relative to
each quantity's largest magnitude, is 2e-15 (rigid) and 7e-15 (Hertz) on this machine. The
limit 1e-11 leaves room for other BLAS/LAPACK builds while staying far below any modelling
difference (a changed coefficient changes these by 1e-6 or more).
"""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu import model as vehicle_model
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel, VehicleStepError
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

ROUND_OFF = 1e-11


def _line():
    bridge = BridgeParameters.paper()
    return Alignment.circular(bridge.radius, 3000.0, cant=bridge.cant).track(0.0)


def _inputs(t: float, n_wheels: int) -> tuple[RailKinematics, np.ndarray]:
    k = np.arange(n_wheels)
    phase = np.maximum(t - 0.01 * k, 0.0)  # a wave reaching the wheels one by one
    rail = RailKinematics(
        np.column_stack([2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase)]),
        np.column_stack([8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase)]),
        np.column_stack([-3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase)]),
        0.05 * np.sin(25 * phase),  # along the track: up to 1.5e-3 of creepage
        3e-4 * np.sin(35 * phase))  # the rail's yaw
    acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
    return rail, acc


def _history(model: VehicleModel, compiled: bool, steps: int = 120) -> list[np.ndarray]:
    model.compiled = compiled
    state = model.equilibrium_state()
    out = []
    for n in range(steps):
        h = 2e-3 if n < steps // 2 else 3e-3  # a step change exercises variable-step BDF2
        rail, acc = _inputs(state.t + h, model.n_wheels)
        for _ in range(2):  # a repeated step from the same state, as in a coupling iteration
            new, wheel = model.step(state, h, rail, acc)
        state = new
        out.append(np.concatenate([state.q, state.qd, state.qdd, state.normal_force,
                                   wheel.force.ravel(), wheel.creepage.ravel()]))
    return out


def _relative_difference(a: list[np.ndarray], b: list[np.ndarray]) -> float:
    a, b = np.array(a), np.array(b)
    scale = np.max(np.abs(b), axis=0)
    scale[scale == 0] = 1.0
    return float(np.max(np.abs(a - b) / scale))


@pytest.mark.parametrize("contact", ["rigid", "hertz"])
def test_compiled_step_equals_the_numpy_step_to_round_off(contact: str, monkeypatch) -> None:
    model = VehicleModel(VehicleParameters.load("pioneer"), _line(), 33.33, 100.0,
                         contact=contact)
    calls = []
    kernel = vehicle_model.bdf2_step

    def counted(*args, **kwargs):
        calls.append(1)
        return kernel(*args, **kwargs)

    monkeypatch.setattr(vehicle_model, "bdf2_step", counted)
    compiled = _history(model, True)
    assert len(calls) == 240  # every step of the compiled history went through the kernel
    reference = _history(model, False)
    assert len(calls) == 240
    assert np.all(np.isfinite(compiled[-1]))
    # the case is not trivial: the car body moves and the wheel loads vary
    assert np.ptp([r[model.n_dof * 3] for r in reference]) > 0.0
    assert _relative_difference(compiled, reference) < ROUND_OFF


def test_compiled_free_wheelset_equals_numpy() -> None:
    """The 5-DOF free wheelset (another layout: other DOF counts and supports)."""
    params = VehicleParameters.load("pioneer")
    model = VehicleModel.free_wheelset(params, _line(), 30.0, 100.0)
    compiled = _history(model, True, steps=60)
    reference = _history(model, False, steps=60)
    assert _relative_difference(compiled, reference) < ROUND_OFF


def test_compiled_step_reports_non_convergence_like_numpy() -> None:
    """One Newton iteration cannot meet a 1e-14 m increment from a cold start: both paths
    raise VehicleStepError at the same end time."""
    model = VehicleModel(VehicleParameters.load("pioneer"), _line(), 33.33, 100.0)
    state = model.equilibrium_state()
    rail, acc = _inputs(2e-3, model.n_wheels)
    times = []
    for compiled in (True, False):
        model.compiled = compiled
        with pytest.raises(VehicleStepError) as err:
            model.step(state, 2e-3, rail, acc, tol=1e-14, max_iter=1)
        times.append(err.value.t)
    assert times[0] == times[1] == pytest.approx(2e-3)
