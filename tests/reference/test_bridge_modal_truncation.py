"""Modal truncation of the paper bridge under a moving train and ground motion, against the
full integrator: the accuracy that a cut-off frequency buys, per rail quantity."""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import ContactPoints

H = 2e-3
SPEED = 33.33
N_STEPS = 400  # 0.8 s: the first 27 m, three car lengths of axles on the first span


@pytest.fixture(scope="module")
def paper() -> BridgeParameters:
    return BridgeParameters.paper()


def _axles() -> np.ndarray:
    """Arc lengths of 40 wheels (five 25 m cars) behind the front wheel [m], left/right."""
    cars = np.arange(5)[:, None] * 25.0
    return np.repeat(-(np.array([0.0, 2.5, 18.0, 20.5])[None, :] + cars).ravel(), 2)


def _rail_history(model: BridgeModel, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Rail displacement and acceleration (steps, 40, 2) under 70 kN wheels entering the
    bridge at 120 km/h, with a three-component ground motion."""
    behind = _axles()
    n = len(behind)
    y = np.tile([0.75, -0.75], n // 2)
    load = np.array([0.0, 3.0e3, -7.0e4])
    state = model.initial_state()
    u, a = [], []
    for k in range(1, N_STEPS + 1):
        t = k * H
        s = 5.0 + SPEED * t + behind
        on = (s >= 0.0) & (s <= length)
        points = ContactPoints(np.ones(n, dtype=np.int64), np.where(on, s, 0.0),
                               np.full(n, SPEED), y, on)
        ground = np.array([1.0 * np.sin(2 * np.pi * 1.2 * t), 0.8 * np.sin(2 * np.pi * 0.9 * t),
                           0.4 * np.sin(2 * np.pi * 2.1 * t)])
        state, rail = model.step(state, H, points, np.where(on[:, None], load, 0.0), ground)
        u.append(rail.u)
        a.append(rail.a)
    return np.array(u), np.array(a)


@pytest.fixture(scope="module")
def histories(paper):
    full = _rail_history(BridgeModel(paper), paper.length)
    modal = {cut: _rail_history(BridgeModel(paper, integrator="modal", cutoff_hz=cut,
                                            n_modes=400), paper.length)
             for cut in (20.0, 50.0)}
    return full, modal


def _error(x: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(x - reference)) / np.max(np.abs(reference)))


def test_truncated_rail_displacements_converge_to_the_full_integrator(histories):
    """Rail displacements at the contact points: the modal solution is the full one
    projected on the retained modes (same Newmark scheme), so its error is the static
    residue of the discarded modes, which falls as the cut-off rises. Measured on this case:
    vertical 0.78 % of the peak at 20 Hz, 0.16 % at 50 Hz (lateral 0.08 %, 0.02 %); the
    bounds leave a factor of about two for the peak's dependence on the load path."""
    (u_full, _), modal = histories
    vertical = {cut: _error(u[..., 1], u_full[..., 1]) for cut, (u, _) in modal.items()}
    lateral = {cut: _error(u[..., 0], u_full[..., 0]) for cut, (u, _) in modal.items()}
    assert vertical[50.0] < vertical[20.0] < 0.02
    assert vertical[50.0] < 3e-3
    assert lateral[50.0] < lateral[20.0] < 2e-3


def test_truncated_rail_accelerations_converge_slowly(histories):
    """Rail accelerations at the contact points (the rigid-contact vehicle's input) carry
    the wheel-passage content of all modes and converge far more slowly with the cut-off
    than displacements: on this case the vertical error is 87 % of the peak at 20 Hz and
    54 % at 50 Hz (lateral 34 %, 15 %), so a truncated bridge needs a check of the wheel
    forces before it replaces the full one in a coupled run (docs/performance.md). Checked:
    the error falls with the cut-off and stays above the displacement's."""
    (u_full, a_full), modal = histories
    accel = {cut: _error(a[..., 1], a_full[..., 1]) for cut, (_, a) in modal.items()}
    disp = {cut: _error(u[..., 1], u_full[..., 1]) for cut, (u, _) in modal.items()}
    assert accel[50.0] < accel[20.0]
    assert all(accel[cut] > disp[cut] for cut in accel)
