"""Steady curving on R = 750 m with cant 0.105 rad: force balance of the quasi-static state."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

G, RADIUS, CANT = 9.81, 750.0, 0.105
BALANCE_SPEED = float(np.sqrt(G * RADIUS * np.tan(CANT)))


@pytest.fixture(scope="module")
def params() -> VehicleParameters:
    return VehicleParameters.load("pioneer")


@pytest.fixture(scope="module")
def curve():
    return Alignment.circular(RADIUS, 3000.0, cant=CANT).track(0.0)


def _equilibrium(params, curve, speed):
    model = VehicleModel(params, curve, speed, 500.0)
    state = model.equilibrium_state()
    return model, state, model.wheel_forces(state)


def test_lateral_wheel_forces_balance_the_uncompensated_acceleration(params, curve):
    """Acceptance: at 120 km/h the wheels push the rails outwards (−y_T) with
    m·(v²/R·cos θ − g·sin θ) in total, within 0.1 % (Newton's second law for the whole
    vehicle in the track plane; the bodies' frames differ in heading by at most 0.015 rad
    along the car, 1 − cos 0.015 = 1.1e-4: measured 1.3e-4)."""
    v = 120 / 3.6
    _, _, forces = _equilibrium(params, curve, v)
    a_unc = v**2 / RADIUS * np.cos(CANT) - G * np.sin(CANT)
    assert -forces.total[1] == pytest.approx(params.total_mass * a_unc, rel=1e-3)


def test_normal_wheel_forces_balance_gravity_and_centrifugal_force(params, curve):
    """The z_T balance: Σ P = m·(g·cos θ + v²/R·sin θ) within 1e-5 (measured 6e-7: the
    bodies' frames differ in heading only, the cant is uniform, so no force tips out of the
    track plane to first order)."""
    v = 120 / 3.6
    _, _, forces = _equilibrium(params, curve, v)
    expected = params.total_mass * (G * np.cos(CANT) + v**2 / RADIUS * np.sin(CANT))
    assert forces.vertical_load.sum() == pytest.approx(expected, rel=1e-5)


def test_balance_speed_leaves_no_net_lateral_force(params, curve):
    """At v = sqrt(g·R·tan θ) = 27.8 m/s the net lateral force vanishes: only curving creep
    forces remain, and they cancel within the vehicle. The acceptance bound was 1 % of the
    weight; the bound here is 1e-3 of the centrifugal force m·v²/R (60 N), which allows the
    bodies' headings (1.3e-4 of it in the 120 km/h balance above; measured 8 N) and fails a
    centrifugal term without cos θ (its 0.55 %, 330 N)."""
    _, _, forces = _equilibrium(params, curve, BALANCE_SPEED)
    centrifugal = params.total_mass * BALANCE_SPEED**2 / RADIUS
    assert abs(forces.total[1]) < 1e-3 * centrifugal


def test_wheelsets_run_outwards_and_outer_wheels_carry_more(params, curve):
    """Above the balance speed the outer (right) wheels are loaded more than the inner ones
    and the wheelsets shift outwards (y < 0) to roll on larger outer radii; the floor feels the
    uncompensated lateral acceleration v²/R·cos θ − g·sin θ, measured along the canted track
    frame T (so the car body's roll on its suspension does not enter), within 2e-3: a floor
    point lies above the rails, on a radius shorter by about its height times sin θ (5.1e-4
    of the value measured)."""
    v = 120 / 3.6
    model, state, forces = _equilibrium(params, curve, v)
    p = forces.vertical_load
    assert np.all(p[1::2] > p[0::2])
    for w in range(1, 5):
        assert state.q[model.dof_names.index(f"wheelset{w}.y")] < 0
    a_unc = v**2 / RADIUS * np.cos(CANT) - G * np.sin(CANT)
    np.testing.assert_allclose(forces.floor_acceleration[:, 0], a_unc, rtol=2e-3)


def test_bogies_steer_the_rails_as_rigid_bogie_curving_predicts(params, curve):
    """Signs of Q (the lateral force on the rail, positive pushing it outwards, towards its
    field side) in steady curving on the left-hand curve (outer rail right, σ = −1).

    At the balance speed only curving creep forces remain. A bogie tangent to the curve at
    its centre yaws its leading wheelset by −κl relative to the local track (pointing
    outwards) and its trailing one by +κl; rolling forward, each wheelset's lateral
    creepage −ψ makes the rails push it the way it points, so the leading wheelset pushes
    the rails inwards (+y_T: its inner wheel pushes the inner rail to its field side,
    Q > 0, its outer wheel the outer rail to the gauge side, Q < 0) and the trailing one
    outwards (outer Q > 0, inner Q < 0). This steering force (≈ 19 kN a wheelset) dwarfs
    the gauge spreading (0.8 kN a wheel, see the straight-track test). At 120 km/h the cant
    deficiency adds m·a_unc outwards, Σ_outer Q − Σ_inner Q = −ΣFy = m·a_unc (0.1 %, as the
    force balance test), and the trailing outer wheels, where gauge spreading, steering and
    cant deficiency all push the outer rail outwards, carry the largest Q and Q/P."""
    _, _, balanced = _equilibrium(params, curve, BALANCE_SPEED)
    q = balanced.lateral_force.reshape(4, 2)  # wheelsets from the front × (left, right)
    lead, trail = q[0::2], q[1::2]
    assert np.all(lead[:, 0] > 0) and np.all(lead[:, 1] < 0)
    assert np.all(trail[:, 0] < 0) and np.all(trail[:, 1] > 0)
    v = 120 / 3.6
    _, _, forces = _equilibrium(params, curve, v)
    q = forces.lateral_force
    a_unc = v**2 / RADIUS * np.cos(CANT) - G * np.sin(CANT)
    assert q[1::2].sum() - q[0::2].sum() == pytest.approx(params.total_mass * a_unc, rel=1e-3)
    trailing_outer = (3, 7)
    assert int(np.argmax(q)) in trailing_outer
    assert int(np.argmax(forces.derailment_factor)) in trailing_outer
    assert np.all(forces.derailment_factor[list(trailing_outer)] > 0)


def test_quasi_static_state_is_steady(params, curve):
    """Stepping from the equilibrium on the circular curve (0.5 s, h = 5 ms) changes no
    coordinate by more than 1e-8 m: the equilibrium solves the same equations the
    integrator does."""
    model, state, _ = _equilibrium(params, curve, 120 / 3.6)
    start = state.q.copy()
    for _ in range(100):
        state, _ = model.step(state, 0.005)
    assert np.max(np.abs(state.q - start)) < 1e-8


def test_run_through_a_transition_settles_on_the_curve(params):
    """At 25 m/s (below the balance speed; the slowest curving mode decays at −0.29 1/s,
    `running_eigenvalues`) through a 100 m clothoid with cant ramp into the arc: the
    transition's transient (up to 17 mm) decays, halving from 5 s to 10 s, and at 10 s the net
    lateral force is within 3 % of the arc's quasi-static value (e^(−0.29·5) ≈ 0.23 of the
    transient left)."""
    from vehicle_fmu.track import Arc, Clothoid, Tangent

    line = Alignment([Tangent(60.0), Clothoid(100.0, 0.0, 1 / RADIUS, 0.0, CANT),
                      Arc(1000.0, 1 / RADIUS, CANT)]).track(0.0)
    model = VehicleModel(params, line, 25.0, 60.0)
    state = model.equilibrium_state()
    deviation = {}
    for k in range(1, 1001):
        state, forces = model.step(state, 0.01)
        if k in (500, 1000):
            quasi = model.equilibrium_state(t=state.t)
            deviation[k] = np.max(np.abs(state.q - quasi.q))
    assert deviation[1000] < 0.5 * deviation[500]
    expected = model.wheel_forces(quasi).total[1]
    assert forces.total[1] == pytest.approx(expected, rel=0.03)


def test_bogie_curving_offset_matches_rigid_bogie_theory(params, curve):
    """At the balance speed with linear creep (μ raised), the mean lateral displacement of a
    bogie's two wheelsets matches rigid-bogie curving theory for coned wheels without flange
    contact, ȳ = −(κ·b·r0/λ)·(1 + (f22/f11)·(l/b)²) = −32 mm (yaw moment balance of the
    longitudinal creep against the lateral creep of the wheelsets' angles of attack ±κl;
    pure rolling alone would give −9.2 mm). Within 15 %: the primary yaw stiffness
    (2·kx·1 m² = 63 MN·m/rad) is only about five times the wheelsets' creep yaw stiffness
    2b²f11, so the bogie is not rigid, and the car body's secondary forces act on it."""
    model = VehicleModel(params, curve, BALANCE_SPEED, 500.0, friction=1e3)
    state = model.equilibrium_state()
    lam, b, r0, l = 0.05, params.contact_semi_spacing, params.wheel_radius, params.semi_wheelbase
    coeff = model.creep_law.coefficients(state.normal_force * np.sqrt(1 + lam**2))
    ratio = float(np.mean(coeff[:, 1] / coeff[:, 0]))
    theory = -(b * r0 / (lam * RADIUS)) * (1 + ratio * (l / b) ** 2)
    y = [state.q[model.dof_names.index(f"wheelset{w}.y")] for w in range(1, 5)]
    assert np.mean(y[:2]) == pytest.approx(theory, rel=0.15)
    assert np.mean(y[2:]) == pytest.approx(theory, rel=0.15)


def test_wheelset_load_transfer_is_the_body_share_less_the_rail_level_couples(params, curve):
    """At 120 km/h (μ = 0.3) the trailing wheelset of each bogie carries 52 % of weight/8
    more on its outer wheel than on its inner one, the leading one 19–22 %. Roll balance of a
    wheelset about its centre explains the difference: the rails' net lateral force F_y on it
    acts at rail level, a height r0 below the axle through which the suspension loads it,
    and is balanced by a load difference ΔP = F_y·r0/(2b) between its wheels (b: half the
    contact spacing); the contact points stay on the rails while the wheelset runs y
    outwards (y < 0), so their loads ΣP act at y from its centre, balanced by
    ΔP = −y·ΣP/(2b). What is left, ΔP + F_y·r0/(2b) + y·ΣP/(2b), is the share of the bodies'
    roll moment each wheelset carries: measured 7.74–8.05 kN on all four (within 2.1 % of
    their mean; checked at 3 %: without the term y·ΣP/(2b), as with normal forces at arms
    fixed at ±(b − λr0) from the wheelset centre, they are within 4.8 % only), against
    6.9–18.7 kN for ΔP itself."""
    v = 120 / 3.6
    model, state, forces = _equilibrium(params, curve, v)
    p, fy = forces.vertical_load, forces.force[:, 1]  # on the rails; y_T to the left
    r0, b = params.wheel_radius, params.contact_semi_spacing
    y = np.array([state.q[model.dof_names.index(f"wheelset{w}.y")] for w in range(1, 5)])
    delta_p = (p[1::2] - p[0::2]) / 2  # outer (right) minus inner (left), per wheelset
    couple = (fy[0::2] + fy[1::2]) * r0 / (2 * b)
    shift = y * (p[0::2] + p[1::2]) / (2 * b)
    body_share = delta_p + couple + shift
    assert np.all(body_share > 0)
    np.testing.assert_allclose(body_share, body_share.mean(), rtol=0.03)
    assert np.ptp(delta_p) > 10 * np.ptp(body_share)  # without the couples: no common share


def test_a_curving_equilibrium_friction_cannot_hold_names_the_reason(params, curve):
    """At 250 km/h on the paper's curve the uncompensated lateral acceleration,
    v²/R·cos θ − g·sin θ = 69.44²/750·cos 0.105 − 9.81·sin 0.105 = 5.39 m/s², exceeds the
    μ·g = 2.94 m/s² (μ = 0.3) that the creep forces can hold without a flange: the failed
    equilibrium says so (it had given only the Newton increment)."""
    from vehicle_fmu.model import VehicleStepError

    speed = 250 / 3.6
    expected = speed**2 / RADIUS * np.cos(CANT) - 9.81 * np.sin(CANT)
    with pytest.raises(VehicleStepError) as failed:
        VehicleModel(params, curve, speed, 500.0).equilibrium_state()
    assert f"is {expected:.3g} m/s², against μ·g = 2.94 m/s²" in str(failed.value)
    assert "lower the speed or raise the friction" in str(failed.value)
