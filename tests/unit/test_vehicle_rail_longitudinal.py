"""The rail's velocity along the track and its yaw in the vehicle's creepages.

A rail whose material moves along the track at v_x under a wheel rolling at speed v changes
the wheel's longitudinal creepage by −v_x/v (docs/interface.md §2): the rail slides forward
under the wheel, so the wheel holds it back. On straight track at rest the longitudinal and
lateral creepages are zero and the spin is the cone's, φ = −σλ/r0, whose lateral force
f23·φ partly saturates the Shen–Hedrick–Elkins law: a small v_x then changes the force of
the wheel on the rail by ε(u0)·f11·Δξx, with Kalker's f11 and f23 of the wheel's load and
ε(u) = 1 − u/3 + u²/27 at u0 = |f23·φ|/(μN).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

SPEED = 33.33  # m/s
RAIL_VX = 1.0e-4  # m/s: a creepage of 3e-6, some 30 N of creep force against μN ≈ 21 kN


def _straight_vehicle(compiled: bool) -> VehicleModel:
    model = VehicleModel(VehicleParameters.load("pioneer"),
                         Alignment.circular(np.inf, 3000.0).track(0.0), SPEED, 100.0)
    model.compiled = compiled
    return model


def _rail(n: int, vx: np.ndarray) -> RailKinematics:
    return RailKinematics(np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)), vx)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_rail_moving_along_the_track_is_held_back_by_the_wheel(compiled: bool) -> None:
    """One step of 10 µs from rest with v_x on wheel 3 only (Newton tolerance 1e-16 m, as
    the step's position increments are β²h² ≈ 4e-11 of its accelerations).

    Its creepage moves by −v_x/v within 1 % (measured 0.32 %: the wheelset's own response
    within the step, which grows as h over a creep time constant of a few ms; 3 % at
    0.1 ms), the other wheels' by less than 0.1 % of that (measured 0.016 %), and the
    force on its rail by ε(u0)·f11 times the creepage change within 1e-4 (measured 3e-6,
    the law's curvature over the change)."""
    model = _straight_vehicle(compiled)
    state = model.equilibrium_state()
    n, h, k, tol = model.n_wheels, 1.0e-5, 2, 1.0e-16
    end, still = model.step(state, h, _rail(n, np.zeros(n)), np.zeros(3), tol=tol)
    vx = np.zeros(n)
    vx[k] = RAIL_VX
    _, moving = model.step(state, h, _rail(n, vx), np.zeros(3), tol=tol)
    d_creepage = moving.creepage[:, 0] - still.creepage[:, 0]
    assert d_creepage[k] == pytest.approx(-RAIL_VX / SPEED, rel=1e-2)
    assert np.abs(np.delete(d_creepage, k)).max() < 1e-3 * RAIL_VX / SPEED
    law = model.creep_law
    magnitude = end.normal_force[k] * np.sqrt(1.0 + model.conicity**2)
    f11, _, f23, _ = law.coefficients(magnitude)[0]
    spin = -model.geometry.side[k] * model.conicity / model.geometry.wheel_radius
    u0 = abs(f23 * spin) / (law.friction * magnitude)
    saturation = 1.0 - u0 / 3.0 + u0**2 / 27.0
    assert 0.9 < saturation < 0.99  # the spin's lateral force matters here
    d_force = moving.force[k, 0] - still.force[k, 0]
    assert d_force == pytest.approx(saturation * f11 * d_creepage[k], rel=1e-4)
    assert d_force < 0.0  # the rail moving forward is held back by the wheel


def test_a_rail_at_rest_along_the_track_is_the_default() -> None:
    """Rail kinematics without v_x are those of a rail at rest along the track: the step is
    bit for bit the step with explicit zeros."""
    model = _straight_vehicle(True)
    state = model.equilibrium_state()
    n = model.n_wheels
    rail = RailKinematics(np.full((n, 2), 1e-5), np.full((n, 2), 1e-4), np.zeros((n, 2)))
    assert np.array_equal(rail.vx, np.zeros(n))
    _, implicit = model.step(state, 5e-3, rail, np.zeros(3))
    _, explicit = model.step(state, 5e-3, RailKinematics(rail.u, rail.v, rail.a, np.zeros(n)),
                             np.zeros(3))
    assert np.array_equal(implicit.force, explicit.force)
    assert np.array_equal(RailKinematics.trusted(rail.u, rail.v, rail.a).vx, np.zeros(n))


def test_a_wheelset_following_a_yawed_rail_does_not_slip() -> None:
    """A rail turned at rest by a small yaw θ (u_y = θ·s, so that its velocity following the
    contact is v_y = v·θ while its material does not move), every wheelset on it following
    it exactly (y = u_y under the wheelset, yaw θ, ẏ = v·θ): the wheels roll along the rail
    without slipping, so the creepages are those of the unyawed rail. Without the rail's
    yaw the lateral creepage would be off by −θ. The creepages are linear in the inputs, so
    the agreement is to round-off (1e-12 of θ). (The creepages of a state are those of
    the NumPy evaluation; the compiled step forms the same ones, to round-off,
    ``test_vehicle_newton_kernel.py``, with a yawed rail among its inputs.)"""
    model = _straight_vehicle(False)
    state = model.equilibrium_state()
    n, theta = model.n_wheels, 1.0e-3
    s = model.wheel_points(state.t).s
    uy = theta * (s - s[0])
    q, qd = state.q.copy(), state.qd.copy()
    for w in range(n // 2):
        iy = model.dof_names.index(f"wheelset{w + 1}.y")
        iyaw = model.dof_names.index(f"wheelset{w + 1}.yaw")
        q[iy] += uy[2 * w]
        q[iyaw] += theta
        qd[iy] += SPEED * theta
    followed = dataclasses.replace(state, q=q, qd=qd)
    u = np.column_stack([uy, np.zeros(n)])
    v = np.column_stack([np.full(n, SPEED * theta), np.zeros(n)])
    yawed = RailKinematics(u, v, np.zeros((n, 2)), np.zeros(n), np.full(n, theta))
    unyawed = RailKinematics(u, v, np.zeros((n, 2)), np.zeros(n))
    base = model.wheel_forces(state).creepage
    change = model.wheel_forces(followed, yawed).creepage - base
    np.testing.assert_allclose(change, 0.0, rtol=0, atol=1e-12 * theta)
    without = model.wheel_forces(followed, unyawed).creepage - base
    np.testing.assert_allclose(without[:, 1], -theta, rtol=1e-9)
