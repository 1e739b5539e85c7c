"""``cosim vehicle-info``: text summary and errors."""

from __future__ import annotations

from cosim.cli import main


def test_text_summary_names_dof_loads_and_modes(capsys):
    """The text form states the 38 DOF, the 58 t total and the static wheel load
    58 000·9.81/8 = 71.12 kN, and lists the car-body bounce."""
    assert main(["vehicle-info"]) == 0
    out = capsys.readouterr().out
    assert "38 degrees of freedom" in out
    assert "total 58000" in out
    assert "71.12" in out
    assert "car-body bounce" in out


def test_unknown_vehicle_is_a_configuration_error(capsys):
    """A missing parameter set is reported on stderr with exit status 2."""
    assert main(["vehicle-info", "--vehicle", "no-such-vehicle"]) == 2
    assert "no vehicle parameter set" in capsys.readouterr().err
