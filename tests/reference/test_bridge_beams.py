"""Straight test beams built with the bridge's own elements, against closed forms.

References: simply supported beam frequencies fn = (n²π/2L²)·sqrt(EI/μ); Frýba's series for
a constant force crossing a simply supported beam; the two-span continuous beam under
uniform load (reactions 3qL/8, 10qL/8, 3qL/8; deflection q·x·(L³ − 3Lx² + 2x³)/(48EI) in
each span, the propped cantilever by symmetry).
"""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.assembly import assemble_full
from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import ContactPoints

E, I, MU, L = 30.0e9, 2.0, 2.0e4, 30.0


def _ss_beam(n_elements: int = 15) -> BridgeParameters:
    return BridgeParameters.simply_supported(L, E, I, MU, max_element_length=L / n_elements)


def test_simply_supported_frequencies_match_closed_form():
    """First five vertical bending frequencies: 15 Hermitian elements with consistent mass
    converge from above as (n·h/L)⁴, so the relative error of mode n is c·n⁴ with one
    constant c. Measured: 1.33e-6, 2.13e-5, 1.07e-4, 3.35e-4, 8.10e-4 for n = 1…5, i.e.
    c = 1.33e-6…1.30e-6. Asserted: every error positive (from above) and below 2e-6·n⁴ (a
    margin of 1.5 on c), which holds mode 1 to 2e-6 where a flat 0.5 % would not notice a
    wrong mass or stiffness of a few per mille."""
    model = BridgeModel(_ss_beam(), damping=None)
    modes = model.modes(20)
    vertical = [f for f, d in zip(modes.frequencies_hz, modes.directions, strict=True)
                if d == "vertical"][:5]
    n = np.arange(1, 6)
    exact = n**2 * np.pi / (2 * L**2) * np.sqrt(E * I / MU)
    error = np.asarray(vertical) / exact - 1.0
    assert np.all(error > 0.0), error
    np.testing.assert_array_less(error, 2e-6 * n**4)


def fryba_midspan(t: np.ndarray, alpha: float, force: float, n_terms: int = 60) -> np.ndarray:
    """Frýba's midspan deflection (positive downward) under a force P moving at speed c."""
    omega1 = (np.pi / L) ** 2 * np.sqrt(E * I / MU)
    omega = alpha * omega1
    w = np.zeros_like(t)
    for n in range(1, n_terms + 1, 2):  # even modes vanish at midspan
        shape = np.sin(n * np.pi / 2)
        if abs(n - alpha) < 1e-12:
            term = (np.sin(n**2 * omega1 * t) - n**2 * omega1 * t
                    * np.cos(n**2 * omega1 * t)) / (2 * n**4)
        else:
            term = (np.sin(n * omega * t) - alpha / n * np.sin(n**2 * omega1 * t)) / (
                n**2 * (n**2 - alpha**2))
        w += term * shape
    return 2 * force * L**3 / (np.pi**4 * E * I) * w


def test_fryba_series_reproduces_published_amplification():
    """The series as coded gives Frýba's published peak dynamic amplification (reference
    README §6) to the 3 decimals quoted: half a unit of the last digit, plus 1e-4 for
    sampling the peak on 20 001 instants."""
    omega1 = (np.pi / L) ** 2 * np.sqrt(E * I / MU)
    published = {0.1: 1.096, 0.3: 1.410, 0.5: 1.705, 0.7: 1.720, 1.0: 1.548}
    for alpha, value in published.items():
        t = np.linspace(0, np.pi / (alpha * omega1), 20001)
        peak = fryba_midspan(t, alpha, 1.0).max() / (L**3 / (48 * E * I))
        assert peak == pytest.approx(value, abs=6e-4)


@pytest.mark.parametrize("integrator", ["full", "modal"])
@pytest.mark.parametrize("alpha", [0.1, 0.5, 1.0])
def test_fryba_moving_force(integrator, alpha):
    """Midspan deflection history within 0.3 % of the series (peak-normalised).

    Newmark average acceleration with h = T1/200 elongates the first period by
    (ω1·h)²/12 ≈ 0.01 %; 20 Hermitian elements and 30 modes (10 vertical, to 250 Hz)
    resolve the static part and the higher modes the series sums. Measured: 0.06–0.11 %
    (docs/bridge.md), so 0.3 % leaves a margin of three for other platforms while a
    regression to the percent level (e.g. a wrong load interpolation or a lost mode)
    fails.
    """
    model = BridgeModel(_ss_beam(20), integrator=integrator, n_modes=30, damping=None)
    omega1 = (np.pi / L) ** 2 * np.sqrt(E * I / MU)
    speed = alpha * omega1 * L / np.pi
    h = 2 * np.pi / omega1 / 200
    n_steps = int(np.floor(L / speed / h))
    force = 1.0e5
    state = model.initial_state()
    mid, times = [], []
    for k in range(1, n_steps + 1):
        t = k * h
        pts = ContactPoints([1], [speed * t], [speed], [0.0], [True])
        state, _ = model.step(state, h, pts, np.array([[0.0, 0.0, -force]]), np.zeros(3),
                              t_end=t)
        mid.append(-model.midpoint_displacement(state)[0])
        times.append(t)
    exact = fryba_midspan(np.array(times), alpha, force)
    err = np.max(np.abs(np.array(mid) - exact)) / np.max(np.abs(exact))
    assert err < 3e-3


def _two_span(n_per_span: int = 12) -> BridgeModel:
    params = BridgeParameters.continuous_beam((L, L), E, I, MU, max_element_length=L / n_per_span)
    return BridgeModel(params, damping=None)


def test_two_span_uniform_load_deflection_and_reactions():
    """Uniform load from a uniform vertical ground acceleration (q = μ·a_g): Hermitian
    elements reproduce the quartic deflection at the nodes exactly for consistent loads;
    between them (most of the 31 points are not nodes of the 2.5 m mesh) the cubic Hermite
    interpolant of the quartic misses it by (q/EI)·ξ²(h − ξ)²/24 ≤ q·h⁴/(384·EI) (at an
    element's middle), 3.3e-7 m or 2.3e-5 of the peak. Measured: 0.99964 of that bound,
    which is the factor (1 − (2d/h)²)² of x = 8.733 m, d = 0.017 m off an element's middle;
    asserted below the bound: the 1.2e-10 m left is 1e-8 of the peak.
    Reactions from K_full·u − f_full at the supports are statically exact for consistent
    loads: measured 7e-14 relative, asserted 1e-9."""
    model = _two_span()
    a_up = 9.81
    q = MU * a_up  # downward load per length [N/m] for an upward ground acceleration
    u = model.static_displacement(ground_acc=np.array([0.0, 0.0, a_up]))
    x = np.linspace(1.0, 2 * L - 1.0, 31)
    w = model.deck_displacement(u, x)[:, 2]
    xs = np.where(x <= L, x, 2 * L - x)
    exact = -q * xs * (L**3 - 3 * L * xs**2 + 2 * xs**3) / (48 * E * I)
    h = L / 12  # element length of _two_span()
    assert np.allclose(np.diff(model.mesh.deck_sigma), h)
    assert np.max(np.abs(w - exact)) <= (1 + 1e-6) * q * h**4 / (384 * E * I)

    k_full, m_full = assemble_full(model.mesh)
    u_full = model.mesh.transformation @ u
    delta = np.zeros(k_full.shape[0])
    delta[2::6] = 1.0
    f_full = -(m_full @ delta) * a_up
    residual = (k_full @ u_full - f_full).reshape(-1, 6)
    supports = [node for node, _ in model.mesh.restraints]
    reactions = residual[supports, 2]  # K·u = f + R: the support reactions R, up
    np.testing.assert_allclose(reactions, [3 * q * L / 8, 10 * q * L / 8, 3 * q * L / 8],
                               rtol=1e-9)


def test_two_span_point_loads_on_the_rail_match_ground_load():
    """The same uniform load applied as rail forces at 4 Gauss points per element (exact
    quadrature of the cubic shape functions) gives the same nodal load to round-off."""
    model = _two_span(6)
    sig = model.mesh.deck_sigma
    gx, gw = np.polynomial.legendre.leggauss(4)
    mid, half = 0.5 * (sig[1:] + sig[:-1]), 0.5 * np.diff(sig)
    s = (mid[:, None] + half[:, None] * gx).ravel()
    wts = (half[:, None] * gw).ravel()
    n = len(s)
    pts = ContactPoints(np.ones(n), s, np.zeros(n), np.zeros(n), np.ones(n, bool))
    forces = np.zeros((n, 3))
    forces[:, 2] = -MU * 9.81 * wts
    load = model.nodal_load(pts, forces)
    expected = model.ground_load(np.array([0.0, 0.0, 9.81]))
    np.testing.assert_allclose(load, expected, atol=1e-9 * np.abs(expected).max())


def test_cantilever_rail_flexibility_matches_beam_theory():
    """Static flexibility of a rail point at the tip of a straight cantilever, with the rail
    at lateral offset e and height h above the centroid, against Euler–Bernoulli/Saint-Venant
    closed forms (axial, two bending planes, torsion and the offset moments). Hermitian and
    linear elements are exact for end loads, so the tolerance is round-off (1e-8)."""
    from bridge_fmu.parameters import RESTRAINTS, Material, Section, Support

    length, e, h = 10.0, 1.5, 0.8
    mat = Material(30e9, 0.25, 2500.0)
    sec = Section(area=2.0, i_y=0.6, i_z=1.1, torsion_constant=0.9)
    params = BridgeParameters(
        radius=np.inf, spans=(length,), azimuth0=0.7, cant=0.0, deck_material=mat,
        deck_section=sec, superimposed_mass=0.0, superimposed_gyration_radius=0.0,
        track_offsets=(e,), rail_height=h, supports=(Support(0, RESTRAINTS),),
        deck_torsion_factor=1.0, max_element_length=2.5, traffic_tracks=(),
    )
    model = BridgeModel(params, damping=None)
    pts = ContactPoints([1], [length], [0.0], [0.0], [True])
    E, G, A, Iy, Iz, J = (mat.youngs_modulus, mat.shear_modulus, sec.area, sec.i_y, sec.i_z,
                          sec.torsion_constant)
    flex = np.zeros((3, 3))
    for k in range(3):
        f = np.zeros((1, 3))
        f[0, k] = 1.0
        flex[:, k] = model.rail_displacement(pts, model.static_displacement(pts, f))[0]
    L = length
    expected = np.array([
        [L / (E * A) + h**2 * L / (E * Iy) + e**2 * L / (E * Iz),
         -e * L**2 / (2 * E * Iz), -h * L**2 / (2 * E * Iy)],
        [-e * L**2 / (2 * E * Iz), L**3 / (3 * E * Iz) + h**2 * L / (G * J),
         -e * h * L / (G * J)],
        [-h * L**2 / (2 * E * Iy), -e * h * L / (G * J),
         L**3 / (3 * E * Iy) + e**2 * L / (G * J)],
    ])
    np.testing.assert_allclose(flex, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())
