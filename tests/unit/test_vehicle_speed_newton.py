"""Newton's method with the matrix kept (``newton_kernel.newton_step``, ``REFRESH_RATE``).

The vehicle step keeps the factors of its Newton matrix from the first iteration while the
increments fall by at least ``REFRESH_RATE`` per iteration, and forms them anew otherwise.
What must hold:

- the factorisation (:func:`lu_factor`, :func:`lu_solve`) solves linear systems as LAPACK
  does, to round-off, also where pivoting is needed (a zero on the diagonal);
- the step converges to the solution of the full Newton method (the matrix formed at every
  iteration, ``REFRESH_RATE = 0``) within what the common convergence test allows: both stop
  with a last increment below ``tol`` [m] in the positions, so their solutions differ by
  about that, divided by β·h for velocities and by (β·h)² for accelerations; forces by the
  acceleration bound times the largest body mass. The bounds below are ten times those;
  the differences seen are two orders of magnitude smaller still;
- the matrix is indeed kept: well under one factorisation per iteration.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu import model as vehicle_model
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.newton_kernel import lu_factor, lu_solve
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

H = 5e-3
TOL = 1e-10  # the step's default Newton tolerance [m]
BH = 2.0 / 3.0 * H  # β·h of BDF2 at a constant step


def test_lu_solves_like_lapack():
    rng = np.random.default_rng(3)
    for n in (1, 5, 38, 46):
        a = rng.normal(size=(n, n)) * (rng.random((n, n)) < 0.4) + np.eye(n)
        if n > 1:
            a[0, 0], a[1, 0] = 0.0, 1.0  # the first pivot must come from another row
        b = rng.normal(size=n)
        factors, piv = a.copy(), np.empty(n, dtype=np.int64)
        lu_factor(factors, piv)
        x = lu_solve(factors, piv, b)
        want = scipy.linalg.solve(a, b)
        assert np.max(np.abs(x - want)) <= 1e-12 * np.max(np.abs(want)) * np.linalg.cond(a)
    singular = np.ones((3, 3))
    with pytest.raises(np.linalg.LinAlgError):
        lu_factor(singular, np.empty(3, dtype=np.int64))


def _run(model: VehicleModel, steps: int = 200) -> np.ndarray:
    """A coupled-like history: rail motion reaching the wheels one by one, a ground motion,
    two calls per instant with different rail inputs."""
    state = model.equilibrium_state()
    k = np.arange(model.n_wheels)
    out = []
    for _ in range(steps):
        t = state.t + H
        acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
        for variant in (0, 1):
            phase = np.maximum(t - 0.01 * k, 0.0) + 1e-3 * variant
            rail = RailKinematics(
                np.column_stack([2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase)]),
                np.column_stack([8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase)]),
                np.column_stack([-3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase)]))
            new, wheel = model.step(state, H, rail, acc)
        state = new
        out.append((state.q, state.qd, state.qdd, state.normal_force, wheel.force))
    return out


def _model(contact: str) -> VehicleModel:
    bridge = BridgeParameters.paper()
    line = Alignment.circular(bridge.radius, 3000.0, cant=bridge.cant).track(0.0)
    return VehicleModel(VehicleParameters.load("pioneer"), line, 33.33, 100.0, contact=contact)


@pytest.mark.parametrize("contact", ["rigid", "hertz"])
def test_kept_matrix_converges_to_the_full_newton_solution(contact, monkeypatch):
    kept_model = _model(contact)
    kept = _run(kept_model)
    full_model = _model(contact)
    full_model.compiled = False  # the NumPy path, with the matrix formed at every iteration
    monkeypatch.setattr(vehicle_model, "REFRESH_RATE", 0.0)
    full = _run(full_model)
    mass = kept_model.layout.mass.max()
    bounds = (10 * TOL, 10 * TOL / BH, 10 * TOL / BH**2, 10 * TOL / BH**2 * mass,
              10 * TOL / BH**2 * mass)
    worst = np.zeros(5)
    for got, want in zip(kept, full, strict=True):
        worst = np.maximum(worst, [np.max(np.abs(a - b)) for a, b in zip(got, want,
                                                                          strict=True)])
    assert np.all(worst <= bounds), (worst, bounds)
    # and the case moves: the loads vary by far more than the bounds
    loads = np.array([f[4][:, 2] for f in full])
    assert np.ptp(loads) > 1e3 * bounds[4]


def test_the_matrix_is_kept(monkeypatch):
    """The NumPy path (the same iteration) counts its factorisations: fewer than one per
    iteration, and the iterations stay few."""
    model = _model("rigid")
    model.compiled = False
    factorisations, solves = [], []
    lu_f, lu_s = scipy.linalg.lu_factor, scipy.linalg.lu_solve
    monkeypatch.setattr(vehicle_model.scipy.linalg, "lu_factor",
                        lambda *a, **k: factorisations.append(1) or lu_f(*a, **k))
    monkeypatch.setattr(vehicle_model.scipy.linalg, "lu_solve",
                        lambda *a, **k: solves.append(1) or lu_s(*a, **k))
    _run(model, steps=100)
    steps = 200  # two calls per instant
    assert len(solves) / steps < 5  # iterations per step
    assert len(factorisations) / len(solves) < 0.6


@pytest.mark.parametrize("where", ["rail", "ground"])
def test_non_finite_inputs_fail_the_step_with_its_error(where):
    """The kernels divide without raising (numba's NumPy error model): a NaN in the rail
    motion or the ground acceleration must still end in the step's own error, for the
    model's compiled step and for a batch of it, not in a silent NaN state."""
    from vehicle_fmu.batch import VehicleBatch
    from vehicle_fmu.model import VehicleStepError

    model = _model("rigid")
    state = model.equilibrium_state()
    rails = np.zeros((model.n_wheels, 8))
    acc = np.array([0.3, 0.2, 0.1])
    if where == "rail":
        rails[2, 1] = np.nan
    else:
        acc[1] = np.nan
    rail = RailKinematics(rails[:, 0:2], rails[:, 2:4], rails[:, 4:6], rails[:, 6], rails[:, 7])
    with pytest.raises(VehicleStepError):
        model.step(state, H, rail, acc)
    batch = VehicleBatch.of([model])
    with pytest.raises(VehicleStepError):
        batch.step((state,), H, rails, acc)
