"""``cosim run`` end to end on a cut-down quick scenario: the co-simulation of the real FMUs
(through FMPy) writes a run file ``cosim summary`` reads; its physics is checked against hand
calculations, and against the monolithic solver run on the same plan."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.cli import main
from cosim.paths import REPO_ROOT
from cosim.results import RunFile
from cosim.study.run import run_scenario_file
from vehicle_fmu.parameters import VehicleParameters

QUICK = REPO_ROOT / "examples" / "quick.toml"
CUT = {"solver.duration_s": 0.3}
"""0.15 s on the approach, then 0.3 s with the first wheelsets on the deck: about 45 steps."""


@pytest.fixture(scope="module")
def cosim_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "quick.h5"
    args = ["run", str(QUICK), "-o", str(out), "--no-progress"]
    for key, value in CUT.items():
        args += ["--set", f"{key}={value}"]
    assert main(args) == 0
    return out


@pytest.fixture(scope="module")
def monolithic_file(tmp_path_factory):
    """Through the batch engineer's entry point, with the solver chosen by an override."""
    out = tmp_path_factory.mktemp("study") / "quick_mono.h5"
    assert run_scenario_file(QUICK, out, {**CUT, "solver.kind": "monolithic"}) is None
    return out


def test_run_file_is_complete_and_summary_reads_it(cosim_file, capsys):
    """The file is marked completed, holds the standard signals of two vehicles on the
    integer grid τ_k = −t_in + k·h, and ``cosim summary --json`` prints its metrics."""
    capsys.readouterr()
    assert main(["summary", str(cosim_file), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "completed"
    with RunFile(cosim_file) as run:
        t = run.time
        assert run.attr("case") == "coupled" and run.attr("record_synthetic")
        assert run.has("vehicle_02/P") and not run.has("vehicle_03/P")
        h = run.attr("step_s")
        np.testing.assert_allclose(t, t[0] + h * np.arange(t.size), rtol=0, atol=1e-12)
        assert t[0] == pytest.approx(-5.0 / (120 / 3.6), abs=1e-12)


def test_static_wheel_loads_carry_the_weight_on_the_canted_curve(cosim_file):
    """On the circular approach at speed, the normal loads of the eight wheels balance
    m·(g·cos φ + v²/R·sin φ) (weight and centripetal force projected on the track normal,
    R = 750 − 2.25 m at track 1), within 0.1 % (the small differences of the bodies' radii
    and heights). Each is weight/8 within 35 % (measured 29.5 % in the steady state on the
    curve, a trailing outer wheel): of the half difference of a trailing wheelset's loads,
    18.7 kN, 8.2 kN balance the couple of the rails' lateral force at rail level, 7.7 kN are
    its share of the bodies' roll moment under the cant deficiency, and 2.7 kN come from the
    wheelset's 28 mm outward offset (the roll balance is checked in
    tests/reference/test_vehicle_curving.py)."""
    p = VehicleParameters.load("pioneer")
    with RunFile(cosim_file) as run:
        p_static = run.constant("vehicle_01/P_static")
        p0 = run.signal("vehicle_02/P")[0]
    mass = p.total_mass
    v, radius, phi = 120 / 3.6, 750.0 - 2.25, 0.105
    normal = mass * (9.81 * math.cos(phi) + v**2 / radius * math.sin(phi))
    assert p_static.sum() == pytest.approx(normal, rel=1e-3)
    np.testing.assert_allclose(p_static, mass * 9.81 / 8, rtol=0.35)
    np.testing.assert_allclose(p0, p_static, rtol=1e-9)


def test_bridge_deflects_downwards_under_the_entering_train(cosim_file):
    """With the first vehicle's front bogie on the first span the deck midpoint (in span 3)
    moves, mostly downwards (its largest excursion, 0.61 mm measured, is a sag), but by
    less than a millimetre; no wheel loses contact."""
    with RunFile(cosim_file) as run:
        uz = run.signal("bridge/midpoint_uz")
        contact = run.signal("vehicle_01/contact")
        on = run.signal("vehicle_01/on_bridge")
    assert uz[0] == 0.0 and 0.0 < np.abs(uz).max() < 1e-3
    assert uz.min() < 0 and -uz.min() == np.abs(uz).max()
    assert contact.all()
    assert on[-1, :4].all() and not on[0].any()


def test_first_wheel_enters_the_bridge_at_analysis_time_zero(cosim_file):
    """The first wheelset starts track.approach_m = 5 m before the bridge and reaches it at
    τ = 0 (the analysis clock), one step later it is on the deck; the rear wheelsets follow
    2.5, 18 and 20.5 m behind (Pioneer: bogie pivots 18 m apart, axles 2.5 m)."""
    with RunFile(cosim_file) as run:
        t, on = run.time, run.signal("vehicle_01/on_bridge")
    h = t[1] - t[0]
    first_on = t[np.argmax(on[:, 0])]
    assert -h / 2 < first_on < h + h / 2
    third_on = t[np.argmax(on[:, 2])] if on[:, 2].any() else None
    assert third_on is not None and third_on == pytest.approx(2.5 / (120 / 3.6), abs=h)


def test_cosimulation_reproduces_the_monolithic_solution(cosim_file, monolithic_file):
    """Both solvers use the same physics; the implicit co-simulation converged to a relative
    tolerance of 1e-6 reproduces the monolithic discrete solution to that tolerance (here
    checked at 1e-5 of each signal's peak, an order of magnitude of margin for the norms)."""
    with RunFile(cosim_file) as a, RunFile(monolithic_file) as b:
        np.testing.assert_array_equal(a.time, b.time)
        for key in ("bridge/midpoint_uz", "bridge/midpoint_ur", "vehicle_01/P",
                    "vehicle_01/Q", "vehicle_02/P", "vehicle_01/wheelset_dy"):
            x, y = a.signal(key), b.signal(key)
            assert np.abs(x - y).max() <= 1e-5 * np.abs(x).max(), key
        assert b.attr("solver") == "monolithic"


def test_floor_accelerations_at_rest_are_the_uncompensated_curving_ones(cosim_file):
    """At t = 0 (quasi-static equilibrium on the R = 747.75 m track-1 curve, cant
    φ = 0.105 rad, v = 33.3 m/s) the floor's specific force, less its value on level track,
    is the same at all three floor points: lateral v²/R·cos φ − g·sin φ (the cant
    deficiency, 0.450 m/s²) and vertical v²/R·sin φ + g·cos φ − g (0.102 m/s²). 0.5 % covers
    the car body's small offsets from the track centre line."""
    v, radius, phi, g = 120 / 3.6, 750.0 - 2.25, 0.105, 9.81
    lateral = v**2 / radius * math.cos(phi) - g * math.sin(phi)
    vertical = v**2 / radius * math.sin(phi) + g * math.cos(phi) - g
    with RunFile(cosim_file) as run:
        for group in ("vehicle_01", "vehicle_02"):
            np.testing.assert_allclose(run.signal(f"{group}/carbody_ay")[0], lateral, rtol=5e-3)
            np.testing.assert_allclose(run.signal(f"{group}/carbody_az")[0], vertical,
                                       rtol=5e-3)
