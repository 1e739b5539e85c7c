"""The wheelsets' lateral position relative to the rails (``VehicleModel.
wheelset_lateral_position``), the quantity that shows how far the flangeless model runs
from a wheel on a rail."""

from __future__ import annotations

import numpy as np

from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment


def _model() -> VehicleModel:
    line = Alignment.circular(750.0, 3000.0, cant=0.105).track(0.0)
    return VehicleModel(VehicleParameters.load("pioneer"), line, 33.33, 100.0)


def test_it_is_each_wheelsets_y_less_the_mean_rail_displacement_of_its_wheels():
    """Wheelset w's coordinate ``wheelset<w>.y`` (found by name) less the mean u_y of its
    wheels 2w − 1 (left) and 2w (right); on rigid rails the coordinate itself."""
    model = _model()
    q = np.zeros(model.n_dof)
    names = model.dof_names
    for w, y in enumerate((0.011, -0.022, 0.033, -0.044), start=1):
        q[names.index(f"wheelset{w}.y")] = y
        q[names.index(f"wheelset{w}.z")] = 0.5  # other coordinates do not enter
    state = model.initial_state(q)
    u = np.zeros((8, 2))
    u[:, 0] = [0.001, 0.003, -0.002, -0.004, 0.0, 0.010, 0.005, 0.005]
    u[:, 1] = 7.0  # vertical rail motion does not enter
    rail = RailKinematics(u, np.zeros((8, 2)), np.zeros((8, 2)))
    np.testing.assert_allclose(model.wheelset_lateral_position(state, rail),
                               [0.011 - 0.002, -0.022 + 0.003, 0.033 - 0.005, -0.044 - 0.005],
                               rtol=0, atol=1e-15)
    np.testing.assert_array_equal(model.wheelset_lateral_position(state),
                                  [0.011, -0.022, 0.033, -0.044])


def test_the_wheelsets_run_outwards_in_the_curve():
    """In quasi-static curving on R = 750 m at 120 km/h (cant 0.105 rad) the flangeless
    wheelsets run 27–37 mm towards the outside of the curve (the rigid-bogie curving offset,
    about 32 mm; tests/reference/test_vehicle_curving.py checks it against the theory),
    beyond a flange clearance of 3–9 mm; the sign is that of the curve's outside (−y_T here)."""
    model = _model()
    position = model.wheelset_lateral_position(model.equilibrium_state())
    assert np.all(position < -0.025) and np.all(position > -0.038)
