"""A third-party vehicle FMU with its own names and units in a study run
(``train.vehicle_fmu`` with ``train.vehicle_mapping``): the C vehicle built with a vendor's
naming (``Fz_2L``, ``AccUp``, ``S0``), its forces in kN and its position parameters in mm
runs the quick scenario through its mapping file exactly as the C vehicle with the
interface's names does."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from fmu_support import VENDOR_MAPPING, vendor_c_vehicle, vendor_name

from cosim.cli import main
from cosim.errors import ConfigurationError
from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.interface.connected_fmu import InterfaceFMU
from cosim.paths import DEFAULT_FMU_DIR, REPO_ROOT
from cosim.results import RunFile
from cosim.scenario import load_scenario
from cosim.study.fmus import project_fmus, third_party_vehicle
from cosim.study.run import run_scenario

QUICK = REPO_ROOT / "examples" / "quick.toml"


@pytest.fixture(scope="module")
def vendor():
    """(vendor FMU, its mapping file, the C vehicle with the interface's names)."""
    project_fmus(16)  # builds the C vehicle too
    fmu, mapping = vendor_c_vehicle()
    return fmu, mapping, DEFAULT_FMU_DIR / "vehicle_c.fmu"


def test_the_mapped_vehicle_runs_the_study_case_as_the_canonical_one(vendor, tmp_path):
    """Case (i) of the quick scenario, 1 s: every signal of the run file (wheel loads in N,
    the bridge's response, the positions) equals that of the C vehicle with the interface's
    own names to 1e-9 of its peak, with the same coupling iterations and residuals within
    1e-6 of the tolerance (a residual is a difference of converged values, where the
    rounding weighs more). Forces cross as kN and back, and the positions the study sets
    (each vehicle's front end, the bridge length) as mm: the values agree to the rounding
    of the factors; a missed conversion would put the forces off by 1000, or the vehicles
    a thousand times farther back."""
    fmu, mapping, canonical = vendor
    base = load_scenario(QUICK).with_overrides({"solver.duration_s": 1.0})
    mapped = run_scenario(base.with_overrides({"train.vehicle_fmu": str(fmu),
                                               "train.vehicle_mapping": str(mapping)}),
                          tmp_path / "mapped.h5", case="train-only")
    plain = run_scenario(base.with_overrides({"train.vehicle_fmu": str(canonical)}),
                         tmp_path / "plain.h5", case="train-only")
    with RunFile(mapped) as a, RunFile(plain) as b:
        assert a.status == b.status == "completed"
        keys = b.signal_keys()
        assert a.signal_keys() == keys and "vehicle_01/P" in keys
        np.testing.assert_array_equal(a.time, b.time)
        np.testing.assert_array_equal(a.signal("coupling/iterations"),
                                      b.signal("coupling/iterations"))
        tolerance = base.solver.tolerance  # the residuals: below it, differences of ~1e-13
        np.testing.assert_allclose(a.signal("coupling/residual"), b.signal("coupling/residual"),
                                   rtol=0, atol=1e-6 * tolerance)
        compared = 0
        for key in keys:
            if key.startswith("coupling/"):
                continue
            x, y = a.signal(key), b.signal(key)
            if not np.isfinite(y).any():
                assert not np.isfinite(x).any(), key
                continue
            peak = np.nanmax(np.abs(y))
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9 * max(peak, 1e-30),
                                       err_msg=key)
            compared += 1
        assert compared > 10
        assert np.nanmax(np.abs(a.signal("vehicle_01/P"))) > 1e4  # in N, not kN


def test_the_vendor_fmu_is_refused_without_its_mapping_or_with_a_wrong_one(vendor, tmp_path,
                                                                           capsys):
    """Without the mapping the FMU is refused in one line that asks for one (it declares
    none of the interface's names; they had been listed, 115 lines); a mapping whose scale
    does not convert kN to N is refused naming the key and the variable; a mapping given
    without a vehicle FMU is a scenario error. Exit status 2, no run file."""
    fmu, mapping, _ = vendor
    train = load_scenario(QUICK).with_overrides({"train.vehicle_fmu": str(fmu)}).train
    with pytest.raises(ConfigurationError, match="not a conforming vehicle FMU") as info:
        third_party_vehicle(train, None)
    assert info.value.problems == [
        "declares none of the 115 variables the vehicle interface requires ('wheel[1].s' "
        "(output Real), …): not a vehicle FMU; an FMU with names of its own needs a mapping "
        "(docs/interface.md §7)"]
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(VENDOR_MAPPING.replace("scale = 1000.0", "scale = 1.0"), encoding="utf-8")
    out = tmp_path / "r.h5"
    status = main(["run", str(QUICK), "-o", str(out), "--no-progress",
                   "--set", f"train.vehicle_fmu={fmu}", "--set", f"train.vehicle_mapping={wrong}"])
    err = capsys.readouterr().err
    assert status == 2 and not out.exists()
    assert "through train.vehicle_mapping" in err
    assert "scale 1 does not convert 'kN' to 'N' (expected 1000)" in err
    status = main(["run", str(QUICK), "-o", str(out), "--no-progress",
                   "--set", f"train.vehicle_mapping={mapping}"])
    assert status == 2 and not out.exists()
    assert "train.vehicle_mapping: maps the variables of train.vehicle_fmu" in (
        capsys.readouterr().err)


def test_the_study_parameters_cross_through_the_mapping(vendor):
    """The vendor FMU names the parameters of docs/interface.md §2.1 ``V``, ``S0``,
    ``TrackNo`` and ``BridgeLength``, the two positions in mm: the study finds them through
    the mapping, presents them under interface names in SI units, and an instance given
    them by interface name places its wheels where the canonical FMU does (a front end at
    −12.5 m taken as mm would put them 12.49 m farther forward) and on the bridge as its
    length in mm says."""
    fmu, mapping, canonical = vendor
    train = load_scenario(QUICK).with_overrides({"train.vehicle_fmu": str(fmu),
                                                 "train.vehicle_mapping": str(mapping)}).train
    located = third_party_vehicle(train, None)
    assert located.study_parameters() == {"speed", "s_front0", "track", "bridge_length"}
    aliases = located.aliases()
    assert (aliases["s_front0"].fmu_name, aliases["s_front0"].scale) == ("S0", 0.001)
    assert (aliases["track"].fmu_name, aliases["track"].converts) == ("TrackNo", False)
    parameters = {"s_front0": -12.5, "bridge_length": 20.0, "speed": 30.0}
    wheels = [f"wheel[{k}].{q}" for k in (1, 8) for q in ("s", "v")]
    positions = []
    for path, names in ((fmu, located.mapping), (canonical, None)):
        probe = InterfaceFMU(path, "vehicle", f"probe_{len(positions)}", names,
                             parameters=parameters)
        try:
            probe.do_step(0.0, 0.5)
            positions.append((probe.get_array(wheels), probe.get(["wheel[1].on_bridge"])))
        finally:
            probe.close()
    (mapped, mapped_on), (plain, plain_on) = positions
    np.testing.assert_allclose(mapped, plain, rtol=1e-14)
    # the front wheelset 2.25 m behind the front end (the C vehicle's overhang), 15 m on
    assert plain[0] == pytest.approx(-12.5 - 2.25 + 30.0 * 0.5, abs=1e-12)
    assert plain[1] == 30.0
    assert mapped_on == plain_on == {"wheel[1].on_bridge": True}


def test_a_study_parameter_in_another_unit_is_refused_unless_mapped(vendor, tmp_path):
    """A parameter the study sets, declared in another unit, needs a mapping entry that
    converts it: ``s_front0`` in mm under its own name without an entry, or with a scale
    that does not convert mm, is refused (the study would set metres); so is ``track``
    declared as a Real. A variable of another causality under such a name is the FMU's own
    and left alone."""
    _, mapping, _ = vendor
    text = mapping.read_text(encoding="utf-8")

    def refused(fmu, mapping_text):
        mapping_file = tmp_path / "m.toml"
        mapping_file.write_text(mapping_text, encoding="utf-8")
        train = load_scenario(QUICK).with_overrides({
            "train.vehicle_fmu": str(fmu), "train.vehicle_mapping": str(mapping_file)}).train
        with pytest.raises(ConfigurationError, match=r"through train\.vehicle_mapping") as info:
            third_party_vehicle(train, None)
        return info.value.problems

    def vendor_fmu(name, edit=None):
        return build_c_vehicle(tmp_path / name, names=vendor_name, force_unit="kN",
                               length_unit="mm", edit_variables=edit)

    own_name = vendor_fmu("own.fmu", lambda vs: [replace(v, name="s_front0")
                                                 if v.name == "S0" else v for v in vs])
    without_entry = text.replace('"s_front0" = { name = "S0", unit = "mm", scale = 0.001 }\n',
                                 "")
    assert without_entry != text
    assert refused(own_name, without_entry) == ["'s_front0' (s_front0): unit 'mm', expected 'm'"]
    wrong_scale = text.replace('name = "S0", unit = "mm", scale = 0.001',
                               'name = "S0", unit = "mm", scale = 1.0')
    assert refused(vendor_fmu("vendor.fmu"), wrong_scale) == [
        "'S0' (s_front0): scale 1 does not convert 'mm' to 'm' (expected 0.001)"]
    real_track = vendor_fmu("real_track.fmu", lambda vs: [
        replace(v, type="Real", unit=None, start=1.0) if v.name == "TrackNo" else v
        for v in vs])
    assert refused(real_track, text) == ["'TrackNo' (track): type Real, expected Integer"]
    as_output = vendor_fmu("output.fmu", lambda vs: [
        replace(v, name="s_front0", causality="output", variability="continuous", start=None)
        if v.name == "S0" else v for v in vs])
    train = load_scenario(QUICK).with_overrides({"train.vehicle_fmu": str(as_output)}).train
    with pytest.raises(ConfigurationError) as info:  # the vendor's names: no mapping
        third_party_vehicle(train, None)
    assert not [p for p in info.value.problems if "s_front0" in p]


def test_a_relative_mapping_is_found_beside_the_scenario(vendor, tmp_path, monkeypatch):
    """``train.vehicle_mapping`` relative to the scenario file's folder, the run started
    from another working directory, as ``train.vehicle_fmu``."""
    fmu, mapping, _ = vendor
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "m.toml").write_text(mapping.read_text(encoding="utf-8"), encoding="utf-8")
    train = load_scenario(QUICK).with_overrides({"train.vehicle_fmu": str(fmu),
                                                 "train.vehicle_mapping": "m.toml"}).train
    monkeypatch.chdir(tmp_path)
    located = third_party_vehicle(train, folder)
    assert located.mapping.fmu_name("wheel[3].Fz") == "Fz_2L"
    assert located.aliases()["wheel[3].Fz"].scale == 1000.0
    assert located.declares("wheel[1].uz", "input")
    assert not located.declares("wheel[1].vx", "input")
