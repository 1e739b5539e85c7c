"""The calibrated curved bridge: target frequencies, mesh convergence, traffic mass,
seismic load mapping and monitoring signs."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import ContactPoints


@pytest.fixture(scope="module")
def paper() -> BridgeParameters:
    return BridgeParameters.paper()


@pytest.fixture(scope="module")
def modes(paper):
    return BridgeModel(paper).modes(10)


def test_first_lateral_mode_is_calibrated(modes):
    """Paper: first lateral (radial) mode 1.57 Hz; issue tolerance ±0.02 Hz."""
    f = modes.frequencies_hz[modes.first("lateral")]
    assert f == pytest.approx(1.57, abs=0.02)


def test_first_lateral_mode_with_ec8_traffic_mass(paper):
    """Paper: 1.48 Hz with the quasi-permanent traffic mass 0.3·Qk; tolerance ±0.02 Hz."""
    m = BridgeModel(paper, ec8_traffic_mass=True).modes(6)
    assert m.frequencies_hz[m.first("lateral")] == pytest.approx(1.48, abs=0.02)


def test_first_ten_frequencies_converge_with_element_length(paper, modes):
    """Halving the element length (deck and piers) changes the first ten frequencies by
    less than 0.5 % (issue acceptance); measured 1.1e-5, as cubic Hermite elements converge
    with the fourth power of the element length for these global modes, so the bound is
    1e-4."""
    fine = BridgeModel(paper.with_element_length(0.5 * paper.max_element_length)).modes(10)
    change = np.abs(fine.frequencies_hz / modes.frequencies_hz - 1.0)
    assert change.max() < 1e-4


def test_traffic_mass_total_equals_line_load_over_track_lengths(paper):
    """The EC8 traffic mass adds ψ2·Qk/g per metre of each loaded track: track j is
    L·(1 − e_j/R) long on the arc, so the added mass moved by a vertical ground motion is
    ψ2·Qk/g·Σ L·(1 − e_j/R), to quadrature round-off."""
    base = BridgeModel(paper).total_mass
    loaded = BridgeModel(paper, ec8_traffic_mass=True).total_mass
    expected = paper.traffic_mass_per_track * sum(
        paper.length * (1 - e / paper.radius) for e in paper.track_offsets)
    np.testing.assert_allclose(loaded - base, expected, rtol=1e-9)


@pytest.mark.parametrize("track", [1, 2])
def test_traffic_mass_of_one_track_follows_its_length_on_the_arc(paper, track):
    """Each track alone: track 1 (e = +2.25 m, inside the left-hand curve) is L·(1 − e/R)
    = 0.3 % shorter than the axis and track 2 (e = −2.25 m, outside) 0.3 % longer, so each
    carries ψ2·Qk/g·L·(1 − e_j/R) to quadrature round-off (1e-9). The sum of both tracks
    cannot tell 1 − κe from 1 + κe (symmetric offsets); one track alone does (6e-3 apart)."""
    base = BridgeModel(paper).total_mass
    alone = replace(paper, traffic_tracks=(track,))
    loaded = BridgeModel(alone, ec8_traffic_mass=True).total_mass
    offset = paper.track_offsets[track - 1]
    expected = paper.traffic_mass_per_track * paper.length * (1 - offset / paper.radius)
    np.testing.assert_allclose(loaded - base, expected, rtol=1e-9)


@pytest.mark.parametrize("track", [1, 2])
def test_traffic_mass_rides_at_the_track_offset_and_rail_height(paper, track):
    """The traffic mass of one track in a unit rotation of every deck cross-section about
    the deck tangent (nodal field θ = tangent, u = 0) has the rotational inertia
    ψ2·Qk/g·L·(1 − e_j/R)·(e_j² + h²): the line mass at offset e_j and rail height h from
    the deck axis. The frequency tests cannot tell this from a mass on the axis (1.497 Hz
    against 1.476 Hz, both within 1.48 ± 0.02). The nodal tangents differ from the element
    chords by up to L_e/(2R), so the inertia is off in the second order, (L_e/(2R))² ≈
    1.7e-6 (measured 1.2e-6), which bounds the relative error."""
    from bridge_fmu.assembly import traffic_mass
    from bridge_fmu.mesh import build_mesh

    mesh = build_mesh(paper)
    rotation = np.zeros(6 * len(mesh.nodes))
    deck = 6 * np.arange(mesh.n_deck_nodes)
    for k in range(3):
        rotation[deck + 3 + k] = mesh.deck_frames[:, k, 0]
    mass = traffic_mass(mesh, paper.traffic_mass_per_track, (track,))
    offset, height = paper.track_offsets[track - 1], paper.rail_height
    expected = (paper.traffic_mass_per_track * paper.length * (1 - offset / paper.radius)
                * (offset**2 + height**2))
    assert rotation @ (mass @ rotation) == pytest.approx(expected, rel=2e-6)


def test_effective_masses_of_first_lateral_and_longitudinal_modes(modes, paper):
    """The dominant modes carry most of the mass in their direction: the longitudinal mode
    mobilises the deck along its chord (North, azimuth of the chord 0), the lateral one
    East; each of them more than half the total mass (an elastic continuous deck with four
    piers: the deck is about 80 % of the total mass)."""
    lon, lat = modes.first("longitudinal"), modes.first("lateral")
    assert modes.effective_mass_ratio[lon, 1] > 0.5
    assert modes.effective_mass_ratio[lat, 0] > 0.5
    assert modes.effective_mass_ratio[lon, 0] < 0.05
    assert modes.effective_mass_ratio[lat, 1] < 0.05


def _ss(azimuth0: float) -> BridgeModel:
    p = BridgeParameters.simply_supported(30.0, 30e9, 2.0, 2.0e4, max_element_length=2.0)
    return BridgeModel(replace(p, azimuth0=azimuth0), damping=None)


@pytest.mark.parametrize("azimuth_deg", [0.0, 35.0, 120.0])
def test_ground_acceleration_maps_onto_bridge_axes_by_azimuth(azimuth_deg):
    """A constant horizontal ground acceleration a across a straight simply supported beam
    whose heading is ψ deflects it laterally by the static q·x·(L³ − 2Lx² + x³)/(24EI),
    q = μ·a (Hermitian elements: exact at the nodes for a consistent load; x = 14 m is a
    node); along the beam it does not bend."""
    model = _ss(math.radians(azimuth_deg))
    psi = math.radians(azimuth_deg)
    a = 2.0
    left = np.array([-math.cos(psi), math.sin(psi), 0.0])
    along = np.array([math.sin(psi), math.cos(psi), 0.0])
    u = model.static_displacement(ground_acc=a * left)
    x, span = 14.0, 30.0
    d = model.deck_displacement(u, np.array([x]))[0]
    expected = 2.0e4 * a * x * (span**3 - 2 * span * x**2 + x**3) / (24 * 30e9 * 2.0)
    # inertia load acts to the right (−left): "radial" on a straight deck is to the right
    assert d[1] == pytest.approx(expected, rel=1e-9)
    assert abs(d[2]) < 1e-9 * expected
    u = model.static_displacement(ground_acc=a * along)
    d = model.deck_displacement(u, np.array([x]))[0]
    assert abs(d[1]) < 1e-9 * expected and abs(d[2]) < 1e-9 * expected


def test_midpoint_signs_follow_the_conventions(paper):
    """Downward rail forces give a negative vertical midpoint displacement; forces towards
    the outside of the curve (−y_T at the midspan) a positive radial one."""
    model = BridgeModel(paper)
    s = [model.mesh.tracks[j].s(model.midpoint_sigma) for j in (0, 1)]
    pts = ContactPoints([1, 2], np.ravel(s), [0.0, 0.0], [0.0, 0.0], [True, True])
    down = model.static_displacement(pts, np.array([[0, 0, -2e5], [0, 0, -2e5]]))
    vertical, _ = model.midpoint_displacement(down)
    assert vertical < 0
    out = model.static_displacement(pts, np.array([[0, -2e5, 0], [0, -2e5, 0]]))
    _, radial = model.midpoint_displacement(out)
    assert radial > 0


def test_modal_integrator_with_many_modes_matches_full_under_ground_motion(paper):
    """Under a smooth three-component ground acceleration pulse the deck midpoint response
    of the modal integrator with all modes below 30 Hz agrees with the full integrator
    (higher modes carry little seismic mass at these frequencies). Measured: vertical
    2.8e-3 of its peak (the vertical ground motion keeps some mass in modes above 30 Hz),
    radial 1.4e-6. Asserted: 5e-3 and 1e-5 of the peaks, where a single 1 % bound for both
    would not notice a lost or mis-scaled lateral mode."""
    full = BridgeModel(paper)
    modal = BridgeModel(paper, integrator="modal", cutoff_hz=30.0)
    h = 0.01
    none = ContactPoints([], [], [], [], [])
    sf, sm = full.initial_state(), modal.initial_state()
    rf, rm = [], []
    for k in range(1, 201):
        t = k * h
        ag = np.array([1.0, 0.6, 0.5]) * np.sin(2 * np.pi * 1.5 * t) * np.exp(-t)
        sf, _ = full.step(sf, h, none, np.zeros((0, 3)), ag)
        sm, _ = modal.step(sm, h, none, np.zeros((0, 3)), ag)
        rf.append(full.midpoint_displacement(sf))
        rm.append(modal.midpoint_displacement(sm))
    rf, rm = np.array(rf), np.array(rm)
    for c, bound in ((0, 5e-3), (1, 1e-5)):  # midpoint_displacement: vertical, radial
        assert np.max(np.abs(rf[:, c] - rm[:, c])) < bound * np.max(np.abs(rf[:, c])), c
