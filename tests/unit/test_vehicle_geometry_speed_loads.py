"""The compiled per-instant parts of the vehicle: frame loads on the DOF, floor accelerations,
wheel indices, the reuse of the suspension on uniform track, and the states the FMU slave
saves without copying them."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.cosim_vehicle_slave import CosimVehicle
from vehicle_fmu.frames import trajectory_frames
from vehicle_fmu.inertia import FrameLoads
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.outputs import floor_acceleration, wheel_outputs
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.state import VehicleState
from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent

G, SPEED = 9.81, 33.33
E_X, E_Z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def params() -> VehicleParameters:
    return VehicleParameters.load("pioneer")


@pytest.fixture(scope="module")
def line():
    """An offset line with a canted clothoid between a tangent and an arc."""
    return Alignment([Tangent(60.0), Clothoid(90.0, 0.0, 1 / 750, 0.0, 0.105),
                      Arc(400.0, 1 / 750, 0.105)], azimuth0=0.7).track(2.0)


def _cross_matrix(w: np.ndarray) -> np.ndarray:
    """W with W·x = w × x, column j = w × e_j (independent of frames.skew)."""
    return np.stack([np.cross(w, e) for e in np.eye(3)], axis=1)


def _varied_state(model: VehicleModel, t: float, seed: int) -> VehicleState:
    rng = np.random.default_rng(seed)
    n = model.n_dof
    return VehicleState(**{**model.initial_state().__dict__, "t": t,
                           "q": 1e-3 * rng.standard_normal(n),
                           "qd": 1e-2 * rng.standard_normal(n),
                           "qdd": 0.3 * rng.standard_normal(n)})


def test_frame_loads_are_the_trajectory_frame_terms(params, line):
    """FrameLoads on a clothoid (Ω, Ω' with all components) against the loads of the
    inertia module's docstring evaluated with cross products: translations
    −m·v²(Ω'×p + Ω×(Ω×p) + Ω×e_x) + m·Rᵀg at p = h·e_z, rotations −I·v²Ω', ground −m·Rᵀ,
    ∂/∂q = −m·v²(Ω̃' + Ω̃Ω̃), ∂/∂q̇ = −2v·m·Ω̃: sums of a few products, 1e-14 of the largest."""
    model = VehicleModel(params, line, SPEED, 150.0)
    lay = model.layout
    frames = trajectory_frames(line, model.body_arc_lengths(0.0))
    loads = FrameLoads.build(lay, frames, SPEED, model.spin_rate, G)
    v = SPEED
    for n in range(lay.n_bodies):
        m, om, om_rate, rot = lay.mass[n], frames.omega[n], frames.omega_rate[n], \
            frames.rotation[n]
        p = lay.height[n] * E_Z
        gamma = v**2 * (np.cross(om_rate, p) + np.cross(om, np.cross(om, p)) + np.cross(om, E_X))
        constant = np.concatenate([-m * gamma + m * rot.T @ (-G * E_Z),
                                   -lay.inertia[n] * v**2 * om_rate])
        w_om, w_rate = _cross_matrix(om), _cross_matrix(om_rate)
        d_dq, d_dqd = np.zeros((6, 6)), np.zeros((6, 6))
        d_dq[:3, :3] = -m * v**2 * (w_rate + w_om @ w_om)
        d_dqd[:3, :3] = -2 * v * m * w_om
        for got, want in ((loads.constant[n], constant), (loads.ground[n], -m * rot.T),
                          (loads.d_dq[n], d_dq), (loads.d_dqd[n], d_dqd),
                          (loads.frame_rate[n], v * om)):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-14 * np.abs(want).max())


def test_frame_loads_on_the_dof_are_the_selected_blocks(params, line):
    """on_dof selects the per-body blocks for the DOF (the wheelsets have no pitch) and
    subtracts them from K and C: one selection and one operation per entry, so exactly the
    block-diagonal 6nb matrices restricted with np.ix_."""
    model = VehicleModel(params, line, SPEED, 150.0)
    lay = model.layout
    frames = trajectory_frames(line, model.body_arc_lengths(0.4))
    loads = FrameLoads.build(lay, frames, SPEED, model.spin_rate, G)
    rng = np.random.default_rng(3)
    n = lay.n_dof
    k, c, f = rng.standard_normal((n, n)), rng.standard_normal((n, n)), rng.standard_normal(n)
    force0, ground, stiffness0, damping0 = loads.on_dof(lay.dof, k, c, f)
    nb, d = lay.n_bodies, lay.dof
    full_dq, full_dqd = np.zeros((6 * nb, 6 * nb)), np.zeros((6 * nb, 6 * nb))
    for b in range(nb):
        full_dq[6 * b:6 * b + 6, 6 * b:6 * b + 6] = loads.d_dq[b]
        full_dqd[6 * b:6 * b + 6, 6 * b:6 * b + 6] = loads.d_dqd[b]
    padded = np.zeros((nb, 6, 3))
    padded[:, :3] = loads.ground
    np.testing.assert_array_equal(stiffness0, k - full_dq[np.ix_(d, d)])
    np.testing.assert_array_equal(damping0, c - full_dqd[np.ix_(d, d)])
    np.testing.assert_array_equal(force0, loads.constant.reshape(-1)[d] + f)
    np.testing.assert_array_equal(ground, padded.reshape(-1, 3)[d])


def test_floor_acceleration_is_the_rigid_body_kinematics(params, line):
    """Floor points r of the car body (±bogie semi-spacing, floor height above the CG):
    a = a_cg + α×r + ω×(ω×r) with a_cg = q̈ + 2vΩ×q̇ + v²(Ω'×p + Ω×(Ω×p) + Ω×e_x) + Rᵀa_g,
    ω = vΩ + θ̇, α = v²Ω' + θ̈, reported as (a − Rᵀg)·(y_T, z_T) − (0, g); evaluated here
    with cross products on a clothoid, a varied state and a ground motion: sums of ~10
    terms of up to 10 m/s², agreement to 1e-13 m/s²."""
    model = VehicleModel(params, line, SPEED, 150.0)
    lay = model.layout
    state = _varied_state(model, 0.2, 5)
    frames = trajectory_frames(line, model.body_arc_lengths(state.t))
    acc_g = np.array([0.8, -0.6, 0.3])
    semi = params.bogie_semi_spacing
    above = params.floor_height - params.car_cg_height
    got = floor_acceleration(lay, frames, state, SPEED, G, acc_g, semi, above)
    car = lay.body_names.index("car")
    idx = [lay.slot_of(car, s) for s in ("x", "y", "z", "roll", "pitch", "yaw")]
    q, qd, qdd = state.q[idx], state.qd[idx], state.qdd[idx]
    om, om_rate, rot, v = frames.omega[car], frames.omega_rate[car], frames.rotation[car], SPEED
    p = q[:3] + lay.height[car] * E_Z
    a_cg = (qdd[:3] + 2 * v * np.cross(om, qd[:3])
            + v**2 * (np.cross(om_rate, p) + np.cross(om, np.cross(om, p)) + np.cross(om, E_X))
            + rot.T @ acc_g)
    omega, alpha = v * om + qd[3:], v**2 * om_rate + qdd[3:]
    for row, x in enumerate((semi, 0.0, -semi)):
        r = np.array([x, 0.0, above])
        a = a_cg + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r)) - rot.T @ (-G * E_Z)
        np.testing.assert_allclose(got[row], [a[1], a[2] - G], rtol=0, atol=1e-13)


def test_floor_acceleration_at_rest_on_level_track_is_zero(params):
    """At rest on level straight track the specific force is g·e_z: the reported floor
    accelerations (less their level-track value) vanish to round-off of g."""
    model = VehicleModel(params, Alignment.circular(np.inf, 500.0).track(0.0), SPEED, 100.0)
    frames = trajectory_frames(model.track, model.body_arc_lengths(0.0))
    zero = model.initial_state()
    got = floor_acceleration(model.layout, frames, zero, 0.0, G, np.zeros(3),
                             params.bogie_semi_spacing, 1.0)
    np.testing.assert_allclose(got, 0.0, atol=1e-14)


def test_wheel_outputs_are_the_contact_geometry_forces_and_indices(params, line):
    """The forces on the rails are minus ContactGeometry.wheel_forces (same expressions,
    1e-15 of the largest); P = −Fz and Q = σ·Fy of the force on the rail (the definition of
    ``WheelForces``: the lateral force on the rail, positive towards its field side), Q/P
    only where P > 0 (NaN for the wheel with a negative normal force), ΔP/P_static. The
    wheelsets are rolled (2 mrad scale), so the normal forces' turn with the roll enters. The
    sign of Q is checked physically in :func:`test_conical_wheels_spread_the_gauge_at_rest`."""
    model = VehicleModel(params, line, SPEED, 150.0)
    rng = np.random.default_rng(11)
    static = model.static_wheel_loads
    normal = static * (1.0 + 0.2 * rng.standard_normal(8))
    normal[5] = -3.0e3
    creep = np.column_stack([2e3 * rng.standard_normal(8), 5e3 * rng.standard_normal(8),
                             50.0 * rng.standard_normal(8)])
    q = 2e-3 * rng.standard_normal(model.n_dof)
    state = VehicleState(**{**model.initial_state(q).__dict__, "normal_force": normal})
    out = wheel_outputs(model.geometry, state, creep, np.zeros((8, 3)), static,
                        np.zeros((3, 2)))
    on_wheel = model.geometry.wheel_forces(normal, creep, q)
    level = model.geometry.wheel_forces(normal, creep, np.zeros(model.n_dof))
    roll = q[model.geometry.wheel_roll]
    np.testing.assert_allclose(on_wheel[:, 1] - level[:, 1], -(1 + 0.05**2) * roll * normal,
                               rtol=1e-9)
    np.testing.assert_allclose(out.force, -on_wheel, rtol=0,
                               atol=1e-15 * np.abs(on_wheel).max())
    p = -out.force[:, 2]
    q_lat = model.geometry.side * out.force[:, 1]
    np.testing.assert_allclose(out.vertical_load, p, rtol=1e-15)
    np.testing.assert_allclose(out.lateral_force, q_lat, rtol=1e-15)
    assert np.isnan(out.derailment_factor[5]) and p[5] < 0
    keep = p > 0
    np.testing.assert_allclose(out.derailment_factor[keep], q_lat[keep] / p[keep], rtol=1e-15)
    np.testing.assert_allclose(out.offload_factor, (static - p) / static, rtol=1e-15,
                               atol=1e-16)
    np.testing.assert_array_equal(out.in_contact, normal > 0)


@pytest.mark.parametrize("friction", [0.3, 1e3])
def test_conical_wheels_spread_the_gauge_at_rest(params, friction):
    """Straight track, equilibrium at 33.33 m/s: each conical wheel's normal force is tilted
    towards the track centre by the contact angle λ, so every wheel pushes its rail outwards
    (gauge spreading): Q > 0 and Q/P > 0 on all eight wheels, equal by symmetry (1e-12).
    The spin creepage φ = −σλ/r0 of a cone gives the lateral creep force Fy = σλ·f23/r0 on
    the wheel, which reduces Q: Q = λN − λ·f23/(r0·√(1 + λ²)) (N the vertical component,
    f23 of the normal force's magnitude N·√(1 + λ²)), so 0 < Q < λN; with linear creep
    (μ = 1e3) Q equals it within 2e-4 (the remaining saturation, u = F′/(μN) ≈ 4e-5, weakens
    the spin force by u/3 and so raises Q by 5e-5 of it); with μ = 0.3 (u ≈ 0.13) Q is
    larger, below λN."""
    model = VehicleModel(params, Alignment.circular(np.inf, 500.0).track(0.0), SPEED,
                         100.0, friction=friction)
    state = model.equilibrium_state()
    forces = model.wheel_forces(state)
    q, normal = forces.lateral_force, state.normal_force
    lam, r0 = model.geometry.conicity, params.wheel_radius
    assert np.all(q > 0) and np.all(forces.derailment_factor > 0)
    np.testing.assert_allclose(q, q[0], rtol=1e-12)
    # the left wheels (σ = +1) push their rail to +y_T, the right ones to −y_T
    np.testing.assert_array_less(0.0, model.geometry.side * forces.force[:, 1])
    assert np.all(q < lam * normal)
    root = np.sqrt(1.0 + lam**2)
    linear = lam * normal - lam * model.creep_law.coefficients(normal * root)[:, 2] / (r0 * root)
    if friction > 1.0:
        np.testing.assert_allclose(q, linear, rtol=2e-4)
    else:
        assert np.all(q > linear)


def test_geometry_reuses_the_suspension_only_on_uniform_track(params, line):
    """A model that has run along the line (its suspension cache filled on the arc) gives
    the same per-instant geometry as a fresh model at each instant: on the arc the
    suspension does not depend on the position, before and on the clothoid it is rebuilt.
    Round-off: the suspension's geometric deformations are differences of positions of
    ~1e3 m (2e-13 m), times springs of up to 3.1e7 N/m: 2e-5 N, 2e-10 of the ~1e5 N
    forces; matrices and frames agree to 1e-13."""
    s_front = 140.0
    travelled = VehicleModel(params, line, SPEED, s_front)
    times = np.arange(0.0, 10.0, 0.37)  # the front from the clothoid to 330 m down the arc
    for t in times:
        travelled._geometry_at(float(t))
    for t in times[::4]:
        travelled._cache.clear()
        old = travelled._geometry_at(float(t))
        new = VehicleModel(params, line, SPEED, s_front)._geometry_at(float(t))
        np.testing.assert_allclose(old.force0, new.force0, rtol=0, atol=2e-5)
        for name in ("stiffness0", "damping0", "ground", "creep_q", "yaw_rate"):
            a, b = getattr(old, name), getattr(new, name)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * max(np.abs(b).max(), 1.0))


@pytest.mark.parametrize("contact", ["rigid", "hertz"])
def test_steps_do_not_change_their_input_state(params, line, contact):
    """States are values: stepping (three calls per instant, as in a coupled step, with
    moving rails and ground motion) leaves every array of the input state as it was, bit
    for bit. The FMU slave saves the state object without copying it on this premise."""
    model = VehicleModel(params, line, SPEED, 250.0, contact=contact)
    state = model.equilibrium_state()
    h = 2e-3
    for n in range(4):
        before = {k: np.copy(v) for k, v in state.__dict__.items()}
        rail = RailKinematics(np.full((8, 2), 1e-5 * n), np.full((8, 2), 1e-3),
                              np.full((8, 2), 0.1 * np.sin(n)))
        for _ in range(3):
            new, _ = model.step(state, h, rail, np.array([0.5, -0.3, 0.2]))
        for key, value in before.items():
            np.testing.assert_array_equal(getattr(state, key), value, err_msg=key)
        state = new


def test_slave_state_saved_without_deep_copy_is_unaffected_by_later_steps():
    """A saved FMU state keeps the state object and copies of the buffers: after further
    steps and a restore the buffers read by the getters hold the saved values again, the
    saved copies were not touched, and a second restore gives the same continuation."""
    slave = CosimVehicle(instance_name="v")
    slave.s_front0 = 30.0
    slave.exit_initialization_mode()
    h = 5e-3
    for n in range(2):
        slave._rail[:, 1] = -1e-4 * (n + 1)
        assert slave.do_step(n * h, h)
    saved = slave._get_fmu_state()
    copies = {k: np.copy(v) for k, v in saved.items() if k != "state"}
    q_saved = saved["state"].q.copy()
    continuations = []
    for _ in range(2):
        for n in range(2, 5):
            slave._rail[:, 1] = 2e-4 * n
            slave._ground[:] = 0.3 * n
            assert slave.do_step(n * h, h)
        continuations.append(slave._out.copy())
        slave._set_fmu_state(saved)
        for key, value in copies.items():
            np.testing.assert_array_equal(saved[key], value, err_msg=key)
            np.testing.assert_array_equal(getattr(slave, f"_{key}"), value, err_msg=key)
        np.testing.assert_array_equal(saved["state"].q, q_saved)
    np.testing.assert_array_equal(continuations[0], continuations[1])
