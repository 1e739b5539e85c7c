"""``cosim check-fmu``: the interface check and the trial run of a vehicle FMU on rigid,
motionless rails (:mod:`cosim.interface.trial`)."""

from __future__ import annotations

import numpy as np
import pytest
from fmu_support import bridge_fmu, vehicle_c_fmu, vendor_c_vehicle

from cosim.cli import main
from cosim.fmu_build.c_vehicle import c_vehicle_parameters
from cosim.interface import InterfaceMapping
from cosim.interface.trial import TRIAL_FRONT_M, VehicleTrial, _judge, trial_vehicle
from vehicle_fmu.parameters import VehicleParameters

G = 9.81  # the C vehicle's gravity [m/s²]


def _c_vehicle_weight() -> float:
    """Weight [N] of the C vehicle's default masses: car body, two bogies, four wheelsets
    (its defaults are those of the Pioneer set, c_vehicle_parameters)."""
    p = c_vehicle_parameters(VehicleParameters.load("pioneer"))
    return (p["mass_body"] + 2 * p["mass_bogie"] + 4 * p["mass_wheelset"]) * G


def test_the_c_vehicle_passes_the_trial_with_its_weight_on_the_rails():
    """On straight rigid rails the C (vertical-plane) vehicle's wheel loads sum to its
    weight, its contact points move at the speed set, and its states replay bit for bit."""
    trial = trial_vehicle(vehicle_c_fmu())
    assert trial.problems == []
    assert trial.speed_mps == pytest.approx(120 / 3.6, rel=1e-9)
    assert trial.wheel_loads_n.sum() == pytest.approx(_c_vehicle_weight(), rel=1e-6)
    assert np.all(trial.offsets_m >= 0) and trial.offsets_m.min() < trial.offsets_m.max()
    assert trial.replay == trial.serialised_replay == "bitwise"


def test_a_vehicle_with_its_own_names_and_units_is_tried_through_its_mapping():
    """The vendor-named C vehicle (forces in kN, positions in mm) gives the same figures in
    the interface's units as the canonical one."""
    fmu, mapping = vendor_c_vehicle()
    vendor = trial_vehicle(fmu, InterfaceMapping.load(mapping))
    canonical = trial_vehicle(vehicle_c_fmu())
    assert vendor.problems == []
    np.testing.assert_allclose(vendor.wheel_loads_n, canonical.wheel_loads_n, rtol=1e-9)
    np.testing.assert_allclose(vendor.offsets_m, canonical.offsets_m, rtol=1e-9)


def _history(loads, speed=120 / 3.6, steps=40, h=0.005):
    """A trial history (steps + 1, 8, 6) of wheels 2 m apart moving at ``speed``."""
    out = np.zeros((steps + 1, 8, 6))
    for n in range(steps + 1):
        out[n, :, 0] = TRIAL_FRONT_M - 2.0 * np.arange(1, 9) + speed * n * h
        out[n, :, 5] = -np.asarray(loads)
    return out


def test_the_judgement_names_what_a_co_simulation_would_trip_on():
    """A wheel lifted (Fz ≥ 0: a sign flipped), contact points off the speed set and a state
    that does not replay are each named; a sound history gives none."""
    params = {"speed": 120 / 3.6, "s_front0": TRIAL_FRONT_M}
    sound = VehicleTrial(40, 0.005, params, replay="bitwise", serialised_replay="bitwise")
    _judge(sound, _history(np.full(8, 7e4)))
    assert sound.problems == []
    np.testing.assert_allclose(sound.offsets_m, 2.0 * np.arange(1, 9))
    bad = VehicleTrial(40, 0.005, params, replay="differs", serialised_replay="bitwise")
    _judge(bad, _history([7e4] * 7 + [-7e4], speed=30.0))
    text = "\n".join(bad.problems)
    assert "not so for wheels [8]" in text
    assert "move at 30 m/s, not at the speed set (33.33 m/s)" in text
    assert "a restored state does not reproduce" in text
    assert "deserialised" not in text


def test_the_command_reports_and_sets_its_exit_status(tmp_path, capsys):
    """Exit 0 and the figures for a conforming vehicle; exit 2 naming the problems for a
    missing file, a malformed mapping, a vehicle FMU checked as a bridge (no slot count)
    and a bridge FMU checked as a vehicle (in one line that guesses what it is)."""
    assert main(["check-fmu", str(vehicle_c_fmu())]) == 0
    out = capsys.readouterr().out
    assert "conforms to the vehicle contact interface" in out and "the trial passed" in out
    assert "kN" in out and "m/s" in out
    assert main(["check-fmu", str(tmp_path / "none.fmu")]) == 2
    assert "no such file" in capsys.readouterr().err
    broken = tmp_path / "names.toml"
    broken.write_text('[variables]\n"wheel[{k}].Fz" = { name = "Fz", colour = 1 }\n')
    assert main(["check-fmu", str(vehicle_c_fmu()), "--mapping", str(broken)]) == 2
    assert "not a mapping file" in capsys.readouterr().err
    assert main(["check-fmu", str(vehicle_c_fmu()), "--kind", "bridge"]) == 2
    assert "structural parameter 'n_contacts'" in capsys.readouterr().err
    assert main(["check-fmu", str(bridge_fmu(8))]) == 2
    err = capsys.readouterr().err
    assert "1 problem" in err and "not a vehicle FMU" in err and "a bridge FMU?" in err
