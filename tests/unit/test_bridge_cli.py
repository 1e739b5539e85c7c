"""The ``cosim modes`` and ``cosim export-bridge`` commands."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from cosim.cli import main


def test_modes_json_reports_calibrated_lateral_modes(capsys):
    """The JSON lists n modes in ascending frequency with direction labels and effective
    mass ratios in [0, 1]; the first lateral mode is at 1.57 ± 0.02 Hz (paper)."""
    assert main(["modes", "-n", "6", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    modes = data["modes"]
    assert [m["mode"] for m in modes] == list(range(1, 7))
    freqs = [m["frequency_hz"] for m in modes]
    assert freqs == sorted(freqs)
    lateral = next(m for m in modes if m["direction"] == "lateral")
    assert lateral["frequency_hz"] == pytest.approx(1.57, abs=0.02)
    for m in modes:
        assert all(0.0 <= v <= 1.0 for v in m["effective_mass_ratio"].values())


def test_modes_with_traffic_mass_lowers_the_lateral_mode(capsys):
    """--ec8-traffic-mass gives the paper's 1.48 ± 0.02 Hz for the first lateral mode."""
    assert main(["modes", "-n", "4", "--json", "--ec8-traffic-mass"]) == 0
    modes = json.loads(capsys.readouterr().out)["modes"]
    lateral = next(m for m in modes if m["direction"] == "lateral")
    assert lateral["frequency_hz"] == pytest.approx(1.48, abs=0.02)


def test_modes_table_and_bad_count(capsys):
    """The table has a header and one line per mode; -n 0 is a configuration error
    (exit status 2 with a message)."""
    assert main(["modes", "-n", "3"]) == 0
    out = capsys.readouterr().out
    assert "direction" in out and len(out.strip().splitlines()) == 4
    assert main(["modes", "-n", "0"]) == 2
    assert "-n must be at least 1" in capsys.readouterr().err


def test_export_bridge_rebuilds_the_mass_and_stiffness(tmp_path):
    """The export is complete enough to rebuild the model: the total element mass equals the
    model's vertical total mass (no point masses), each element's length equals the
    distance of its nodes, and every restraint and rigid offset is listed."""
    out = tmp_path / "bridge.json"
    assert main(["export-bridge", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    params = BridgeParameters.paper()
    model = BridgeModel(params)
    xyz = np.array([[n["x"], n["y"], n["z"]] for n in data["nodes"]])
    mass = 0.0
    for el in data["elements"]:
        a, b = el["nodes"]
        assert el["length"] == pytest.approx(np.linalg.norm(xyz[b] - xyz[a]), rel=1e-12)
        mass += el["mass"]["mass_per_length"] * el["length"]
    assert mass == pytest.approx(model.total_mass[2], rel=1e-12)
    assert len(data["rigid_offsets"]) == len(params.piers)
    assert sum(r["restrained"] == ["all"] for r in data["restraints"]) == len(params.piers)
    deck_torsion = {el["section"]["torsion_constant"] for el in data["elements"]
                    if el["kind"] == "deck"}
    assert deck_torsion == {params.deck_section.torsion_constant * params.deck_torsion_factor}
    assert data["units"]["youngs_modulus"] == "Pa"


def test_export_bridge_reports_unwritable_file(tmp_path, capsys):
    """A file in a missing folder is reported as an error, exit status 2."""
    assert main(["export-bridge", "--json", str(tmp_path / "missing" / "x.json")]) == 2
    assert "cannot write" in capsys.readouterr().err
