"""The quasi-static equilibrium's two iterations: Newton's method on the coordinates and the
normal forces together, and the iteration on the coordinates alone that decides where the
first does not converge."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu import model as vehicle_model
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel, VehicleStepError
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

RADIUS, CANT = 750.0, 0.105  # the paper's curve


@pytest.fixture(scope="module")
def params() -> VehicleParameters:
    return VehicleParameters.load("pioneer")


def _counted(model: VehicleModel) -> list[int]:
    """Count the model's evaluations (a list of one counter)."""
    count = [0]
    evaluate = model._evaluate

    def counted(*args, **kwargs):
        count[0] += 1
        return evaluate(*args, **kwargs)

    model._evaluate = counted
    return count


@pytest.mark.parametrize(("radius", "kmh"), [(np.inf, 120.0), (RADIUS, 120.0),
                                             (RADIUS, 200.0), (RADIUS, 220.0)])
def test_the_joint_newton_iteration_finds_the_fixed_point_iterations_equilibrium(
        params, radius, kmh):
    """Straight track and the paper's curve up to 220 km/h (the wheelsets 7–36 mm aside in
    the curve, a wheel nearly unloaded at 200 and lifting at 220): the joint iteration takes
    at most seven evaluations (in the curve the fixed-point one more than 15 to the same
    tolerance) and ends at the fixed-point iteration's equilibrium, taken to 1e-13 (its
    linear convergence leaves an error of several times its last step): coordinates within
    1e-10 m (a tenth of the tolerance of a step, which the quadratic convergence passes by
    far), normal forces within 1e-9 of the weight."""
    line = Alignment.circular(radius, 3000.0, cant=0.0 if np.isinf(radius) else CANT)
    model = VehicleModel(params, line.track(0.0), kmh / 3.6, 500.0)
    count = _counted(model)
    state = model.equilibrium_state()
    joint = count[0]
    geo = model._geometry_at(0.0)
    count[0] = 0
    model._equilibrium_fixed_point(geo, RailKinematics.zeros(8), 1e-9, 200)
    assert joint <= 7 and (np.isinf(radius) or count[0] > 15)
    ind, normal = model._equilibrium_fixed_point(geo, RailKinematics.zeros(8), 1e-13, 2000)
    np.testing.assert_allclose(state.q, model.geometry.reduction @ ind, rtol=0, atol=1e-10)
    np.testing.assert_allclose(state.normal_force, normal, rtol=0, atol=1e-9 * model._weight)


def test_the_equilibrium_is_one(params):
    """On the paper's curve at 120 km/h the generalised forces at the equilibrium vanish
    (TᵀF within 1e-6 N of the weight's 5e5 N) and its normal forces are the multipliers of
    that state to 1e-9 of the weight: a root of the equations both iterations solve."""
    model = VehicleModel(params, Alignment.circular(RADIUS, 3000.0, cant=CANT).track(0.0),
                         120 / 3.6, 500.0)
    state = model.equilibrium_state()
    ev = model._evaluate(state.q, np.zeros(model.n_dof), model._geometry_at(0.0),
                         RailKinematics.zeros(8), np.zeros(3), state.normal_force,
                         elastic=False)
    red = model.geometry.reduction
    assert np.max(np.abs(red.T @ ev.force)) < 1e-6
    multipliers = model._multipliers(np.zeros(model.n_dof), ev.force)
    np.testing.assert_allclose(state.normal_force, multipliers, rtol=0,
                               atol=1e-9 * model._weight)


def test_without_an_equilibrium_on_the_rails_the_fixed_point_iteration_decides(params,
                                                                            monkeypatch):
    """At 250 km/h friction cannot hold the vehicle in the paper's curve: the joint
    iteration does not converge within its iterations and the fixed-point one diverges, so
    the equilibrium fails with the reason. Given 60 iterations the joint one would return a
    root with a wheelset metres off the rails: that is what its limit keeps out."""
    curve = Alignment.circular(RADIUS, 3000.0, cant=CANT).track(0.0)
    model = VehicleModel(params, curve, 250 / 3.6, 500.0)
    with pytest.raises(VehicleStepError, match="creep forces can hold"):
        model.equilibrium_state()
    found = model._equilibrium_newton(model._geometry_at(0.0), RailKinematics.zeros(8),
                                      1e-9, 60)
    assert found is not None
    ind, _ = found
    lateral = model.wheelset_lateral_positions(model.geometry.reduction @ ind, np.zeros(8))
    assert np.max(np.abs(lateral)) > 1.0
    assert vehicle_model.EQUILIBRIUM_NEWTON_ITERATIONS < 20
