"""FMU archives the master refuses before the run, with the reason, and all at once.

The single defects (not a zip, no modelDescription.xml, FMI 3.0, model exchange only, no
binary at all, an entry escaping the folder) are in ``test_master_fmu_failures.py``; missing
contact-interface variables in ``test_fmu_mismatched.py``. Here: an FMU whose only binaries
are for other platforms, and a system with several unusable FMUs and a connection to a
variable that does not exist, refused by ``cosim simulate`` in one message before any FMU
is instantiated and before any results file is written.
"""

from __future__ import annotations

import zipfile

import pytest

from cosim.cli import main
from cosim.master.extraction import FmuRefusedError, inspect_fmu, platform_folder
from cosim.master.testing.cfmu import MASS_SPRING_ID, build_mass_spring_fmu

OTHER_PLATFORMS = {"linux64": ".so", "win64": ".dll", "darwin64": ".dylib"}


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def moved_binaries(source, target):
    """Copy the FMU with its binary moved to every platform folder but this one."""
    here = platform_folder()
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename.startswith("binaries/"):
                for folder, suffix in OTHER_PLATFORMS.items():
                    if folder != here:
                        dst.writestr(f"binaries/{folder}/{MASS_SPRING_ID}{suffix}", data)
            else:
                dst.writestr(item.filename, data)
    return target


def test_binary_only_for_other_platforms_is_refused(tmp_path, fmu):
    """Binaries for the two other platforms but not this one: refused, naming this platform's
    folder and the missing binary."""
    target = moved_binaries(fmu, tmp_path / "elsewhere.fmu")
    with zipfile.ZipFile(target) as archive:
        assert sum(n.startswith("binaries/") for n in archive.namelist()) == 2
    with pytest.raises(FmuRefusedError) as info:
        inspect_fmu(target)
    here = platform_folder()
    assert f"no binary for this platform ({here}): binaries/{here}/{MASS_SPRING_ID}.*" in str(
        info.value)


def test_simulate_refuses_every_bad_fmu_and_connection_before_the_run(tmp_path, fmu, capsys):
    """Three components — one not a zip, one with binaries for other platforms only, one
    good: exit status 2, one message listing both refused FMUs with their reasons (the
    connection is checked once every FMU loads: next test); no results file is created."""
    (tmp_path / "text.fmu").write_text("not an archive")
    moved_binaries(fmu, tmp_path / "elsewhere.fmu")
    system = tmp_path / "system.toml"
    system.write_text(f"""
name = "refused"
[[component]]
name = "a"
fmu = "text.fmu"
[[component]]
name = "b"
fmu = "elsewhere.fmu"
[[component]]
name = "c"
fmu = "{fmu}"
[[connection]]
from = "c.x"
to = "c.no_such_input"
""")
    out = tmp_path / "never.h5"
    code = main(["simulate", str(system), "--stop", "1", "--step", "0.1", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "2 problems" in err
    assert "component a:" in err and "not a zip archive" in err
    assert "component b:" in err and "no binary for this platform" in err
    assert not out.exists()


def test_connection_to_a_missing_variable_is_refused_before_instantiation(tmp_path, fmu,
                                                                         capsys):
    """All FMUs usable, but a connection names an input the FMU lacks: exit status 2 with
    the connection and the variable named; no results file."""
    system = tmp_path / "system.toml"
    system.write_text(f"""
name = "missing"
[[component]]
name = "c"
fmu = "{fmu}"
[[connection]]
from = "c.x"
to = "c.no_such_input"
""")
    out = tmp_path / "never.h5"
    code = main(["simulate", str(system), "--stop", "1", "--step", "0.1", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "no_such_input" in err
    assert not out.exists()
