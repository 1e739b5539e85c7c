"""Creep law: Hertz ellipse, Kalker's linear coefficients and Shen–Hedrick–Elkins saturation."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.creep import CreepLaw, hertz_semi_axes, kalker_coefficients, shen_hedrick_elkins
from vehicle_fmu.newton_kernel import CreepConstants, creep_forces
from vehicle_fmu.parameters import VehicleParameters

# a few rows of Kalker's table (shared reference kalker-coefficients.csv), written out here
# as the independent source: (side, g, C11..C33 at ν = 0.25, C11..C33 at ν = 0.5)
TABLE_ROWS = [
    ("ab", 0.5, (3.62, 3.01, 0.929, 1.93), (4.83, 3.14, 1.07, 2.22)),
    ("ab", 1.0, (4.12, 3.67, 1.47, 1.19), (5.2, 3.98, 1.63, 1.16)),
    ("ba", 0.7, (4.54, 4.21, 1.95, 0.965), (5.58, 4.67, 2.18, 0.852)),
]


@pytest.fixture(scope="module")
def law() -> CreepLaw:
    p = VehicleParameters.load("pioneer")
    return CreepLaw(p.wheel_radius, p.rail_crown_radius, p.young_modulus, p.poisson_ratio, 0.3)


@pytest.mark.parametrize(("side", "g", "c025", "c05"), TABLE_ROWS)
def test_kalker_coefficients_interpolate_the_table_in_poisson_ratio(side, g, c025, c05):
    """At a tabulated g the coefficients are the table's, linear in ν (ν = 0.3 is 1/5 of the
    way from 0.25 to 0.5); only round-off separates them (1e-12)."""
    ratio = g if side == "ab" else 1.0 / g
    got = kalker_coefficients([ratio], 0.3)[0]
    expected = 0.8 * np.array(c025) + 0.2 * np.array(c05)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    np.testing.assert_allclose(kalker_coefficients([ratio], 0.25)[0], c025, rtol=1e-12)


def test_kalker_coefficients_between_rows_are_linear_in_g():
    """The model's ellipse (b/a ≈ 0.75 under the static load, a/b = 1.33) lies between the
    rows b/a = 0.7 and 0.8 of the table's "ba" side: the coefficients are linear in g = b/a
    there (interpolating in a/b instead would differ by up to 0.4 %: 1/0.75 lies 0.47 of
    the way from 1/0.8 to 1/0.7, not halfway), at ν = 0.25 to round-off."""
    row_07 = np.array([4.54, 4.21, 1.95, 0.965])  # "ba", g = 0.7, ν = 0.25
    row_08 = np.array([4.36, 3.99, 1.75, 1.04])   # "ba", g = 0.8, ν = 0.25
    got = kalker_coefficients([1.0 / 0.75], 0.25)[0]
    np.testing.assert_allclose(got, 0.5 * (row_07 + row_08), rtol=1e-12)


def test_circular_hertz_contact_matches_the_sphere_formula():
    """A = B (θ = 90°, m = n = 1) is a sphere of radius R on a plane: a = (3NR/(4E*))^(1/3)
    with E* = E/(2(1 − ν²)) (classical Hertz); identical up to round-off."""
    e, nu, radius, force = 2.1e11, 0.3, 0.46, 8e4
    a, b = hertz_semi_axes([force], 0.5 / radius, 0.5 / radius, e, nu)
    e_star = e / (2 * (1 - nu**2))
    expected = (3 * force * radius / (4 * e_star)) ** (1 / 3)
    np.testing.assert_allclose([a[0], b[0]], [expected, expected], rtol=1e-12)


def test_elliptic_hertz_contact_uses_the_tabulated_m_n():
    """B = 3A gives cos θ = (B − A)/(A + B) = 0.5, θ = 60°, a tabulated angle (reference
    README §3: m = 1.486, n = 0.717, written out here): a = m·c along the direction of the
    smaller curvature A, b = n·c, c = [1.5·N(1 − ν²)/(E(A + B))]^(1/3); only the round-off
    of arccos at 60° separates them (1e-12). Swapping A and B swaps the semi-axes."""
    e, nu, force, curv_a = 2.1e11, 0.3, 8e4, 0.5 / 0.46
    curv_b = 3.0 * curv_a
    c = (1.5 * force * (1 - nu**2) / (e * (curv_a + curv_b))) ** (1 / 3)
    a, b = hertz_semi_axes([force], curv_a, curv_b, e, nu)
    np.testing.assert_allclose([a[0], b[0]], [1.486 * c, 0.717 * c], rtol=1e-12)
    a, b = hertz_semi_axes([force], curv_b, curv_a, e, nu)
    np.testing.assert_allclose([a[0], b[0]], [0.717 * c, 1.486 * c], rtol=1e-12)


def test_small_creepages_give_kalker_linear_forces(law):
    """Creepages of 2e-5 give u = F′/(μN) ≈ 0.01: the saturation factor 1 − u/3 + u²/27
    differs from 1 by about 0.4 %, so the forces equal the linear Kalker values within 0.5 %
    (acceptance) while the saturation is still visible (> 0.1 %)."""
    normal = np.array([7e4, 7e4, 7e4])
    f = law.coefficients(normal)
    xi = np.array([[2e-5, 0, 0], [0, 2e-5, 0], [1e-5, -1e-5, 2e-5]])
    forces = law.forces(xi, normal)[0]
    f11, f22, f23, f33 = f.T
    linear = np.column_stack([
        -f11 * xi[:, 0],
        -f22 * xi[:, 1] - f23 * xi[:, 2],
        f23 * xi[:, 1] - f33 * xi[:, 2],
    ])
    mask = np.abs(linear) > 0
    np.testing.assert_allclose(forces[mask], linear[mask], rtol=5e-3)
    assert 1e-3 < np.max(np.abs(forces[mask] / linear[mask] - 1)) < 5e-3  # saturation acts


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.6, -0.8, 0.0)])
def test_large_creepages_saturate_at_the_friction_limit(law, direction):
    """With creepages of 5 % the linear resultant is hundreds of times μN, so the law gives
    the resultant μN (Coulomb limit; exact beyond u = 3) within 0.5 % (acceptance)."""
    normal = np.array([7e4])
    xi = 0.05 * np.array([direction])
    forces = law.forces(xi, normal)[0]
    np.testing.assert_allclose(np.hypot(forces[0, 0], forces[0, 1]), 0.3 * 7e4, rtol=5e-3)


MU, LOAD = 0.3, 7e4
#: creepage directions (ξx, ξy, φ [1/m]): longitudinal, lateral, and a mix with spin
DIRECTIONS = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.6, -0.8, 2.0)]


def _numpy_law(law, xi, normal):
    return shen_hedrick_elkins(xi, law.coefficients(normal), normal, MU)[0]


def _kernel_law(law, xi, normal):
    c = CreepConstants(law)
    return creep_forces(xi, normal, c.size, *c.semi_axes, c.coefficients, MU)[0]


def _creepage_at(law, direction, u):
    """Creepages along ``direction`` whose linear resultant F′ is u·μN at N = LOAD, with the
    linear (Kalker) forces there, from the README §3 formulas written out here."""
    f11, f22, f23, f33 = law.coefficients(np.array([LOAD]))[0]
    xi_x, xi_y, spin = direction
    fx, fy, mz = -f11 * xi_x, -f22 * xi_y - f23 * spin, f23 * xi_y - f33 * spin
    scale = u * MU * LOAD / np.hypot(fx, fy)
    return scale * np.array([direction]), scale * np.array([fx, fy, mz])


@pytest.mark.parametrize("evaluate", [_numpy_law, _kernel_law], ids=["numpy", "kernel"])
@pytest.mark.parametrize("direction", DIRECTIONS)
@pytest.mark.parametrize("u", [0.5, 1.0, 2.0, 2.9])
def test_saturation_follows_the_shen_hedrick_elkins_polynomial(law, evaluate, direction, u):
    """At u = F′/(μN) in {0.5, 1, 2, 2.9} the resultant is F_R = μN·(u − u²/3 + u³/27)
    (reference README §3: 0.4213, 0.7037, 0.9630, 0.99996 of μN) and Fx, Fy and Mz are the
    linear forces scaled by ε = F_R/F′, for the NumPy law and the compiled kernel; round-off
    only (1e-12). A wrong cubic (u²/9 for u²/27) is 10 % off at u = 1."""
    xi, linear = _creepage_at(law, direction, u)
    forces = evaluate(law, xi, np.array([LOAD]))[0]
    resultant = MU * LOAD * (u - u**2 / 3 + u**3 / 27)
    assert np.hypot(forces[0], forces[1]) == pytest.approx(resultant, rel=1e-12)
    np.testing.assert_allclose(forces, resultant / (u * MU * LOAD) * linear, rtol=1e-12,
                               atol=1e-12 * np.abs(linear).max())


@pytest.mark.parametrize("evaluate", [_numpy_law, _kernel_law], ids=["numpy", "kernel"])
def test_saturation_is_continuous_at_u_3(law, evaluate):
    """The polynomial u − u²/3 + u³/27 = 1 − (1 − u/3)³ reaches μN with zero slope at u = 3
    and the law is μN beyond: F_R/(μN) at u = 3 ∓ 1e-6 is 1 within 1e-11 on both sides (the
    cubic approach (δ/3)³ ≈ 4e-20, plus round-off), and the limit at u = 3.5."""
    direction = DIRECTIONS[2]
    for u in (3.0 - 1e-6, 3.0, 3.0 + 1e-6, 3.5):
        xi, _ = _creepage_at(law, direction, u)
        forces = evaluate(law, xi, np.array([LOAD]))[0]
        assert np.hypot(forces[0], forces[1]) / (MU * LOAD) == pytest.approx(1.0, abs=1e-11)
    # zero slope: F_R/(μN) at u = 3 − 0.03 is 1 − (0.01)³ = 1 − 1e-6, where a kink would
    # leave 1 − 0.01·(slope) ≈ 1e-2 short
    xi, _ = _creepage_at(law, direction, 2.97)
    forces = evaluate(law, xi, np.array([LOAD]))[0]
    assert np.hypot(forces[0], forces[1]) / (MU * LOAD) == pytest.approx(1.0 - 1e-6, abs=1e-12)


def test_creep_jacobian_matches_finite_differences():
    """The analytic ∂F/∂ξ of the saturated law against central differences (step 1e-9 on
    creepages of 1e-4..1e-3: truncation ~1e-10 relative) in the non-linear range u ≈ 1–3."""
    rng = np.random.default_rng(4)
    coeff = np.tile([1.2e7, 1.1e7, 2.0e4, 3.0e1], (6, 1))
    normal = np.full(6, 7e4)
    xi = rng.uniform(-1.5e-3, 1.5e-3, size=(6, 3))
    _, jac = shen_hedrick_elkins(xi, coeff, normal, 0.3)
    step = 1e-9
    for j in range(3):
        d = np.zeros(3)
        d[j] = step
        up, _ = shen_hedrick_elkins(xi + d, coeff, normal, 0.3)
        down, _ = shen_hedrick_elkins(xi - d, coeff, normal, 0.3)
        np.testing.assert_allclose(jac[:, :, j], (up - down) / (2 * step), rtol=1e-5, atol=1e-3)


def test_no_force_without_normal_load(law):
    """A wheel without normal force (loss of contact) transmits no creep force."""
    forces, jac, rate = law.forces(np.array([[1e-3, 1e-3, 0.1]]), np.array([0.0]))
    assert np.all(forces == 0) and np.all(jac == 0) and np.all(rate == 0)


def test_normal_force_rate_matches_finite_differences(law):
    """∂(Fx, Fy, Mz)/∂N (exact power laws of the coefficients in N, and the friction limit)
    against central differences of ±1 N on 20–90 kN, in the partly saturated range."""
    normal = np.array([2e4, 5e4, 9e4])
    xi = np.array([[1e-3, -2e-3, 0.1], [5e-4, 1e-4, -0.05], [-3e-4, 8e-4, 0.0]])
    _, _, rate = law.forces(xi, normal)
    up = law.forces(xi, normal + 1.0)[0]
    down = law.forces(xi, normal - 1.0)[0]
    np.testing.assert_allclose(rate, (up - down) / 2.0, rtol=1e-4, atol=1e-7)
