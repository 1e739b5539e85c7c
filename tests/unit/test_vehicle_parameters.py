"""Vehicle parameter sets: loading, sources, validation."""

from __future__ import annotations

import pytest

from vehicle_fmu.parameters import VehicleParameters


def test_pioneer_set_has_the_published_masses_and_sources():
    """Antolín et al. (2013) motor car: 42 400 + 2·3 400 + 4·2 200 = 58 000 kg."""
    p = VehicleParameters.load("pioneer")
    assert p.total_mass == pytest.approx(58000.0)
    assert p.vehicle_length == 25.0
    assert "Antolín" in p.source("car_mass")
    assert "assumed" in p.source("car_inertia_x")
    assert p.hertz_stiffness == pytest.approx(p.hertz_coefficient**-1.5)


def test_bad_file_reports_every_problem(tmp_path):
    """Two broken entries and a missing table are all named in one error."""
    text = (VehicleParameters.load.__globals__["resources"].files("vehicle_fmu")
            .joinpath("data", "pioneer.toml").read_text(encoding="utf-8"))
    text = text.replace('mass = { value = 42400.0', 'mass = { value = -1.0')
    text = text.replace('value = 0.46, unit = "m"', 'value = "big", unit = "m"')
    text = text.replace("[traction]", "[unused]")
    path = tmp_path / "broken.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as err:
        VehicleParameters.load(path)
    message = str(err.value)
    assert "[car_body] mass" in message
    assert "[wheelset] wheel_radius" in message
    assert "[traction] stiffness_x: missing" in message


def test_unknown_name_is_rejected():
    with pytest.raises(ValueError, match="no vehicle parameter set"):
        VehicleParameters.load("no-such-vehicle")
