"""FMU failures are reported with the instance, the FMI call, the time and the FMU's reason,
and a refused step leaves the FMU as it was."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import SubsystemError
from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.fmu_build.python_fmus import build_bridge_fmu
from cosim.interface.connected_fmu import InterfaceFMU

BEAM = """
[geometry]
radius = inf
spans = [20.0]
azimuth0_deg = 0.0
cant = 0.0
[deck]
superimposed_mass = 0.0
superimposed_gyration_radius = 0.0
material = { youngs_modulus = 3.0e10, poisson_ratio = 0.25, density = 1.0e4 }
section = { area = 1.0, i_y = 1.0, i_z = 1.0, torsion_constant = 2.0 }
[tracks]
offsets = [0.0]
rail_height = 0.0
[[supports]]
boundary = 0
restraints = ["longitudinal", "vertical", "lateral", "torsion"]
[[supports]]
boundary = 1
restraints = ["vertical", "lateral", "torsion"]
[mesh]
max_element_length = 2.0
[traffic_mass]
tracks = []
"""


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("faults")
    beam = folder / "beam.toml"
    beam.write_text(BEAM)
    return (build_bridge_fmu(folder / "bridge.fmu", 2), build_c_vehicle(folder / "c.fmu"),
            beam)


def _load(fmu: InterfaceFMU, s: float) -> None:
    fmu.set({"contact[1].active": True, "contact[1].track": 1, "contact[1].s": s,
             "contact[1].v": 10.0, "contact[1].Fz": -1e5})


def test_contact_off_the_bridge_is_refused_and_leaves_no_trace(fmus):
    """An active contact point 25 m along a 20 m deck: fmi2DoStep fails with the bridge's
    reason; the FMU then steps exactly like a fresh one (the refused step changed nothing)."""
    bridge, _, beam = fmus
    params = {"parameter_file": str(beam)}
    fmu = InterfaceFMU(bridge, "bridge", "span1", parameters=params)
    fresh = InterfaceFMU(bridge, "bridge", "span2", parameters=params)
    try:
        _load(fmu, 25.0)
        with pytest.raises(SubsystemError) as info:
            fmu.do_step(0.0, 0.01)
        text = str(info.value)
        assert "span1: fmi2DoStep failed at t = 0 s" in text
        assert "outside the bridge" in text
        for f in (fmu, fresh):
            _load(f, 5.0)
            f.do_step(0.0, 0.01)
        names = ["contact[1].uz", "contact[1].az", "deck_mid.uz"]
        np.testing.assert_array_equal(fmu.get_array(names), fresh.get_array(names))
    finally:
        fmu.close()
        fresh.close()


def test_c_vehicle_reports_bad_calls(fmus):
    """A foreign serialised state and a negative step are errors with the FMU's reason."""
    _, vehicle, _ = fmus
    fmu = InterfaceFMU(vehicle, "vehicle", "car")
    try:
        with pytest.raises(SubsystemError, match="expected 1"):
            fmu.deserialize_state(b"not a state")
        with pytest.raises(SubsystemError, match="must be positive"):
            fmu.do_step(0.0, -0.01)
    finally:
        fmu.close()


def test_unsafe_unzip_folder_is_refused(fmus, tmp_path):
    """pythonfmu crashes on '#' or '%' in the resources path: refused before unzipping."""
    bridge, _, beam = fmus
    with pytest.raises(SubsystemError, match="unsafe path"):
        InterfaceFMU(bridge, "bridge", "b", parameters={"parameter_file": str(beam)},
                     unzip_dir=tmp_path / "run#1")
