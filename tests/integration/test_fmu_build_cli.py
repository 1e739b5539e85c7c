"""``cosim build-fmus``: builds the three FMUs, valid, and is idempotent."""

from __future__ import annotations

from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.cli import main


def test_build_fmus_builds_three_valid_fmus_once(tmp_path, capsys):
    """The first call builds bridge.fmu (with the requested slot count), vehicle.fmu and
    vehicle_c.fmu, all passing validate_fmu; a second call rebuilds nothing."""
    out = tmp_path / "fmus"
    assert main(["build-fmus", "--out", str(out), "--contacts", "2"]) == 0
    first = capsys.readouterr().out
    names = ("bridge.fmu", "vehicle.fmu", "vehicle_c.fmu")
    assert first.count(": built") == 3
    for name in names:
        assert validate_fmu(str(out / name)) == []
    md = read_model_description(str(out / "bridge.fmu"))
    assert next(v for v in md.modelVariables if v.name == "n_contacts").start == "2"
    stamps = {name: (out / name).stat().st_mtime_ns for name in names}
    assert main(["build-fmus", "--out", str(out), "--contacts", "2"]) == 0
    assert capsys.readouterr().out.count(": up to date") == 3
    assert stamps == {name: (out / name).stat().st_mtime_ns for name in names}


def test_build_fmus_refuses_zero_contacts(tmp_path, capsys):
    """A slot count below one is a configuration error (exit status 2), nothing is built."""
    assert main(["build-fmus", "--out", str(tmp_path), "--contacts", "0"]) == 2
    assert "--contacts must be at least 1" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
