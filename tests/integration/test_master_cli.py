"""`cosim simulate` end to end: TOML, .ssd and .ssp give identical results; CSV and HDF5 files.

The system is the split two-mass oscillator as two C FMUs (fmus/test_fmus/mass_spring.c),
with an Integer and a Boolean connection as well. Identical means bit-identical: the same FMUs,
parameters and connections in the same order must give the same floating-point operations.
"""

from __future__ import annotations

import csv
import zipfile

import h5py
import numpy as np
import pytest

from cosim.cli import main
from cosim.master.hdf5_recorder import FORMAT_VERSION, read_results
from cosim.master.ssp_format import write_ssd
from cosim.master.testing.systems import K_MIDDLE, K_WALL, oscillator_exact
from cosim.master.toml_format import load_toml_system

SYSTEM = f"""
name = "oscillator"
[[component]]
name = "left"
fmu = "mass_spring.fmu"
[component.start]
k_wall = {K_WALL}
k_couple = {K_MIDDLE}
x0 = 1.0
tag_in = 4
[[component]]
name = "right"
fmu = "mass_spring.fmu"
[component.start]
k_wall = {K_WALL}
k_couple = {K_MIDDLE}
[[connection]]
from = "left.x"
to = "right.u"
[[connection]]
from = "right.x"
to = "left.u"
[[connection]]
from = "left.tag_out"
to = "right.tag_in"
[[connection]]
from = "left.x_positive"
to = "right.flag_in"
"""

ARGS = ["--stop", "1", "--step", "0.01", "--scheme", "gauss-seidel", "--implicit",
        "--acceleration", "iqn-ils", "--tol", "1e-10", "--interpolate", "--no-progress"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The same system as .toml, .ssd (FMU beside it) and .ssp (FMU inside)."""
    from cosim.master.testing.cfmu import build_mass_spring_fmu

    folder = tmp_path_factory.mktemp("systems")
    (folder / "mass_spring.fmu").write_bytes(build_mass_spring_fmu().read_bytes())
    (folder / "oscillator.toml").write_text(SYSTEM)
    description = load_toml_system(folder / "oscillator.toml")
    write_ssd(description, folder / "oscillator.ssd")
    with zipfile.ZipFile(folder / "oscillator.ssp", "w") as ssp:
        ssd = (folder / "oscillator.ssd").read_text().replace('source="mass_spring.fmu"',
                                                              'source="resources/ms.fmu"')
        ssp.writestr("SystemStructure.ssd", ssd)
        ssp.write(folder / "mass_spring.fmu", "resources/ms.fmu")
    return folder


def simulate(system, out) -> None:
    assert main(["simulate", str(system), *ARGS, "-o", str(out)]) == 0


def test_toml_ssd_and_ssp_give_identical_results(files, tmp_path):
    """Same columns, bit-identical values (implicit Gauss–Seidel, IQN-ILS, interpolation)."""
    results = {}
    for suffix in ("toml", "ssd", "ssp"):
        simulate(files / f"oscillator.{suffix}", tmp_path / f"{suffix}.h5")
        results[suffix] = read_results(tmp_path / f"{suffix}.h5")
    for suffix in ("ssd", "ssp"):
        assert results[suffix]["columns"].keys() == results["toml"]["columns"].keys()
        for name, values in results["toml"]["columns"].items():
            assert np.array_equal(results[suffix]["columns"][name], values), name


def test_results_match_the_exact_oscillator(files, tmp_path):
    """Implicit Gauss–Seidel with interpolated inputs is second order; with exact
    sub-integration its error at H = 0.01 s is 6.2e-3 m (reference test); the FMU's default
    10 Runge–Kutta sub-steps (0.001 s, ω·dt ≤ 0.02) add about 1e-7 m, so it stays below 1e-2 m."""
    simulate(files / "oscillator.toml", tmp_path / "r.h5")
    results = read_results(tmp_path / "r.h5")
    u1, u2 = oscillator_exact(results["time"])
    assert np.max(np.abs(results["columns"]["left.x"] - u1)) < 1e-2
    assert np.max(np.abs(results["columns"]["right.x"] - u2)) < 1e-2
    assert results["status"] == "completed"


def test_csv_has_time_and_one_column_per_output(files, tmp_path):
    """Header: time, then instance.variable of every output (Real, Integer, Boolean); 101 rows
    for 0..1 s at 0.01 s; the Integer connection carries left's start value 4 to right."""
    out = tmp_path / "r.csv"
    simulate(files / "oscillator.toml", out)
    with out.open() as f:
        rows = list(csv.reader(f))
    expected = ["time"] + [f"{i}.{v}" for i in ("left", "right") for v in ("x", "v", "f_out")]
    expected += [f"{i}.{v}" for i in ("left", "right") for v in ("counter", "tag_out")]
    expected += [f"{i}.{v}" for i in ("left", "right") for v in ("flag_out", "x_positive")]
    header = rows[0]
    assert sorted(header) == sorted(expected) and header[0] == "time"
    assert len(rows) == 102
    assert float(rows[-1][0]) == pytest.approx(1.0)
    assert rows[-1][header.index("right.tag_out")] == "4"
    h5 = tmp_path / "r.h5"
    simulate(files / "oscillator.toml", h5)
    values = read_results(h5)["columns"]["left.x"]
    assert np.allclose([float(r[header.index("left.x")]) for r in rows[1:]], values, rtol=1e-15)


def test_hdf5_layout_is_versioned_with_units(files, tmp_path):
    """The documented layout: version, time units, names and units of the outputs, one
    diagnostics row per step (all converged), wall times per subsystem."""
    out = tmp_path / "r.h5"
    simulate(files / "oscillator.toml", out)
    with h5py.File(out) as f:
        assert f.attrs["format_version"] == FORMAT_VERSION
        assert f["time"].attrs["units"] == "s"
        names = [str(n) for n in f["outputs/real"].attrs["names"]]
        units = dict(zip(names, (str(u) for u in f["outputs/real"].attrs["units"]),
                         strict=True))
        assert units["left.x"] == "m" and units["left.f_out"] == "N"
        assert f["diagnostics/iterations"].shape == (100,)
        assert np.all(f["diagnostics/converged"][:] == 1)
        assert f["diagnostics/seconds"].shape == (100, 2)


def test_bad_arguments_are_reported_as_configuration_errors(files, tmp_path, capsys):
    """A step that does not divide the interval: exit status 2 and the reason."""
    code = main(["simulate", str(files / "oscillator.toml"), "--stop", "1", "--step", "0.3",
                 "-o", str(tmp_path / "x.h5")])
    assert code == 2
    assert "not a multiple" in capsys.readouterr().err


def test_step_every_iteration_turns_the_skipping_of_unchanged_fmus_off(files, tmp_path, capsys):
    """``--step-every-iteration`` builds an implicit scheme that steps every FMU in every
    iteration; the results are bitwise those of the default (these FMUs are functions of
    their restored state and inputs). Without ``--implicit`` the flag is refused (exit 2)."""
    import argparse

    from cosim.cli.commands import simulate as command

    parser = argparse.ArgumentParser()
    command.configure(parser)
    every = parser.parse_args([str(files / "oscillator.toml"), *ARGS, "--step-every-iteration",
                               "-o", str(tmp_path / "every.h5")])
    assert command._scheme(every).skip_unchanged is False
    default = parser.parse_args([str(files / "oscillator.toml"), *ARGS, "-o", "x.h5"])
    assert command._scheme(default).skip_unchanged is True
    assert main(["simulate", str(files / "oscillator.toml"), *ARGS, "--step-every-iteration",
                 "-o", str(tmp_path / "every.h5")]) == 0
    simulate(files / "oscillator.toml", tmp_path / "default.h5")
    a, b = (read_results(tmp_path / f"{n}.h5")["columns"] for n in ("every", "default"))
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    code = main(["simulate", str(files / "oscillator.toml"), "--stop", "1", "--step", "0.01",
                 "--step-every-iteration", "-o", str(tmp_path / "x.h5")])
    assert code == 2
    assert "--step-every-iteration needs --implicit" in capsys.readouterr().err


def test_errors_inside_an_ssp_name_the_archive(files, tmp_path, capsys):
    """A problem of the SystemStructure.ssd inside an .ssp names the archive and the file in
    it, not the temporary folder it was extracted to (which is gone by then)."""
    bad = tmp_path / "bad.ssp"
    ssd = (files / "oscillator.ssd").read_text().replace('source="mass_spring.fmu"',
                                                         'source="resources/none.fmu"')
    with zipfile.ZipFile(bad, "w") as ssp:
        ssp.writestr("SystemStructure.ssd", ssd)
    assert main(["simulate", str(bad), *ARGS, "-o", str(tmp_path / "x.h5")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}!/resources/none.fmu: no such file" in err
    assert "cosim-ssp-" not in err
    with zipfile.ZipFile(bad, "w") as ssp:
        ssp.writestr("SystemStructure.ssd", "<ssd:SystemStructureDescription")
    assert main(["simulate", str(bad), *ARGS, "-o", str(tmp_path / "x.h5")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}!/SystemStructure.ssd: 1 problem" in err and "cosim-ssp-" not in err


def test_options_the_scheme_would_not_use_are_refused(files, tmp_path, capsys):
    """--omega, --measure, --tol, ... without --implicit, --omega with an acceleration that
    takes none and --order with Jacobi had been ignored silently; they are refused, all
    named, and nothing is run."""
    out = tmp_path / "x.h5"
    code = main(["simulate", str(files / "oscillator.toml"), "--stop", "1", "--step", "0.01",
                 "--omega", "0.3", "--measure", "absolute", "--tol", "1e-9", "--max-iter", "9",
                 "--order", "a,b", "-o", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    for flag in ("--omega", "--measure", "--tol", "--max-iter"):
        assert f"{flag} needs --implicit" in err
    assert "--order needs --scheme gauss-seidel" in err
    assert not out.exists()
    code = main(["simulate", str(files / "oscillator.toml"), *ARGS, "--acceleration", "newton",
                 "--omega", "0.3", "-o", str(out)])
    assert code == 2
    assert "--omega needs --acceleration constant, aitken, iqn-ils" in capsys.readouterr().err
