"""The Newton Jacobian of the vehicle's generalised forces against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent


@pytest.mark.parametrize("contact", ["rigid", "hertz"])
def test_force_derivatives_match_central_differences(contact):
    """−∂F/∂q, −∂F/∂q̇ and ∂F/∂N (suspension, trajectory-frame inertia and gyroscopic terms,
    saturated creep, Hertz normal forces, the normal forces' turn with the wheelsets' offset
    from the displaced rails and roll) at a perturbed curving state in a clothoid with
    cant, against central differences (steps 1e-7 m, 1e-6 m/s, 1 N; truncation and
    round-off below 1e-5 of each column's scale)."""
    params = VehicleParameters.load("pioneer")
    line = Alignment([Tangent(50.0), Clothoid(100.0, 0.0, 1 / 750, 0.0, 0.105),
                      Arc(500.0, 1 / 750, 0.105)]).track(0.0)
    model = VehicleModel(params, line, 33.33, 120.0, contact=contact)
    state = model.equilibrium_state()
    rng = np.random.default_rng(7)
    q = state.q + rng.normal(0.0, 1e-4, model.n_dof)
    qd = rng.normal(0.0, 1e-2, model.n_dof)
    geo = model._geometry_at(0.0)
    # rails displaced (the normal forces' turn depends on the wheelset's offset from them)
    rail = RailKinematics(rng.normal(0.0, 2e-3, (8, 2)), rng.normal(0.0, 1e-2, (8, 2)),
                          np.zeros((8, 2)))
    acc = np.array([0.5, -0.3, 0.2])
    normal = state.normal_force

    def force(q_, qd_, n_):
        return model._evaluate(q_, qd_, geo, rail, acc, n_).force

    ev = model._evaluate(q, qd, geo, rail, acc, normal)
    for matrix, step, which in ((ev.d_dq, 1e-7, 0), (ev.d_dqd, 1e-6, 1)):
        numeric = np.empty_like(matrix)
        for j in range(model.n_dof):
            d = np.zeros(model.n_dof)
            d[j] = step
            args_up = [q, qd]
            args_dn = [q, qd]
            args_up[which] = args_up[which] + d
            args_dn[which] = args_dn[which] - d
            numeric[:, j] = -(force(*args_up, normal) - force(*args_dn, normal)) / (2 * step)
        scale = np.maximum(np.abs(numeric).max(axis=0), 1.0)
        np.testing.assert_array_less(np.abs(matrix - numeric).max(axis=0), 1e-5 * scale)
    if contact == "rigid":
        numeric = np.column_stack([
            (force(q, qd, normal + e) - force(q, qd, normal - e)) / 2.0
            for e in np.eye(8)
        ])
        scale = np.maximum(np.abs(numeric).max(axis=0), 1e-3)
        np.testing.assert_array_less(np.abs(ev.d_dnormal - numeric).max(axis=0), 1e-4 * scale)
