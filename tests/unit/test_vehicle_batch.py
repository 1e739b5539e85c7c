"""Several vehicles stepped in one compiled call (``vehicle_fmu.batch``) against each
vehicle's own ``VehicleModel.step``.

Each vehicle's step in the batch is the same compiled step with the same arguments, so its
state and wheel forces must be those of its own step bit for bit (``assert_array_equal``,
types and memory layout included): any difference means the batch changed a step. The cases
cover what the batch handles itself: vehicles at different places (their own instant
arguments) with rigid and Hertz contact in one call, a re-step of some of them under new
rails from the same start states (the others' results kept), consecutive steps from the
batch's own end states (its stacked arrays reused), a change of step size, a loss of
contact, and a step that does not converge.
"""

from __future__ import annotations

import numpy as np
import pytest
from vehicle_step_support import SPEED, assert_same_step, fleet_rails, own_step, three_vehicles

from vehicle_fmu.batch import VehicleBatch
from vehicle_fmu.model import VehicleModel, VehicleStepError
from vehicle_fmu.parameters import VehicleParameters


@pytest.fixture(scope="module")
def vehicles():
    return three_vehicles()


def test_batch_steps_are_each_vehicles_own_steps_bit_for_bit(vehicles):
    """Thirty steps (2 ms, then 3 ms): per step all three vehicles under one rail motion,
    then vehicles 0 and 2 again under another from the same start states (vehicle 1 kept);
    the second call's end states start the next step."""
    batch = VehicleBatch.of(vehicles)
    assert batch is not None
    states = tuple(v.equilibrium_state() for v in vehicles)
    lost = []
    for n in range(30):
        h = 2e-3 if n < 15 else 3e-3
        t = states[0].t + h
        acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
        first = batch.step(states, h, fleet_rails(t, n, 0), acc)
        again = batch.step(states, h, fleet_rails(t, n, 1), acc, np.array([True, False, True]),
                           first)
        for m, model in enumerate(vehicles):
            assert_same_step((first.state(m), first.wheel_forces(m)),
                         own_step(model, states[m], h, fleet_rails(t, n, 0), m, acc))
            assert_same_step((again.state(m), again.wheel_forces(m)),
                         own_step(model, states[m], h, fleet_rails(t, n, 1 if m != 1 else 0), m,
                                   acc))
        np.testing.assert_array_equal(
            again.forces, np.concatenate([again.wheel_forces(m).force for m in range(3)]))
        states = tuple(again.state(m) for m in range(3))
        lost.append(np.isfinite(states[0].contact_lost_at[0]))
    assert any(lost), "the falling rail lifts vehicle 0's wheel 1 off"


def test_a_step_that_does_not_converge_raises_the_models_own_error(vehicles):
    batch = VehicleBatch.of(vehicles)
    states = tuple(v.equilibrium_state() for v in vehicles)
    rails, acc = fleet_rails(2e-3, 0, 0), np.array([0.8, 0.6, 0.3])
    with pytest.raises(VehicleStepError) as own:
        own_step(vehicles[0], states[0], 2e-3, rails, 0, acc, max_iter=1)
    with pytest.raises(VehicleStepError) as batched:
        batch.step(states, 2e-3, rails, acc, max_iter=1)
    assert str(batched.value) == str(own.value)


def test_bad_input_is_refused_and_unbatchable_vehicles_get_no_batch(vehicles):
    batch = VehicleBatch.of(vehicles)
    states = tuple(v.equilibrium_state() for v in vehicles)
    with pytest.raises(ValueError, match="step size must be positive"):
        batch.step(states, 0.0, np.zeros((24, 8)), np.zeros(3))
    with pytest.raises(ValueError, match=r"rails of shape \(24, 8\)"):
        batch.step(states, 2e-3, np.zeros((16, 8)), np.zeros(3))
    assert VehicleBatch.of([]) is None
    numpy_model = VehicleModel(VehicleParameters.load("pioneer"), vehicles[0].track, SPEED, 40.0)
    numpy_model.compiled = False
    assert VehicleBatch.of([vehicles[0], numpy_model]) is None
