"""``cosim record``: table and JSON of intensity measures, the figure-3 plot."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from cosim.cli import main
from cosim.ground_motion.intensity import intensity_measures
from cosim.ground_motion.synthetic import default_motion
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2


def test_synthetic_json_matches_the_library_and_is_labelled(capsys):
    """With no file the command reports the embedded record, three rows marked synthetic,
    whose numbers are those of the library functions on the same motion (to JSON's float
    round trip, exact)."""
    assert main(["record", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    motion = default_motion()
    assert [row["component"] for row in rows] == ["SYNTHETIC E-W", "SYNTHETIC N-S", "SYNTHETIC U-D"]
    for column, row in enumerate(rows):
        assert row["synthetic"] is True
        m = intensity_measures(motion.acceleration_enu[:, column], motion.dt_s)
        assert row["npts"] == m.npts
        assert row["pga_g"] == pytest.approx(m.pga_mps2 / STANDARD_GRAVITY_MPS2, rel=1e-15)
        assert row["arias_duration_5_95_s"] == m.arias_duration_s
        assert row["fourier_peak_hz"] == m.fourier_peak_hz


def test_table_and_plot_of_a_written_file(tmp_path, capsys):
    """A 2 Hz sine of 0.1 g in an AT2 file: the table shows PGA 0.1000 g and a 2.00 Hz
    peak; the plot is a PNG file."""
    dt, n = 0.005, 2000
    values = 0.1 * np.sin(2 * np.pi * 2.0 * np.arange(n) * dt + 0.3)
    fields = [f"{v:15.7E}" for v in values]
    lines = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        "Sine, 1/1/2000, Lab, 90",
        "ACCELERATION TIME SERIES IN UNITS OF G",
        f"NPTS=   {n}, DT=   .0050 SEC,",
    ]
    lines += ["".join(fields[i : i + 5]) for i in range(0, n, 5)]
    path = tmp_path / "SINE-LAB090.AT2"
    path.write_text("\n".join(lines) + "\n")
    png = tmp_path / "fig3.png"
    assert main(["record", str(path), "--synthetic", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if "SINE-LAB090.AT2" in line).split()
    assert row[2] == str(n) and row[4] == "0.1000" and row[8] == "2.00"
    assert "SYNTHETIC" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"figure {png}" in out  # where the figure went


def test_an_all_zero_component_is_a_named_error_not_a_traceback(tmp_path, capsys):
    """An AT2 file of zeros reads, but its Arias duration is undefined: the command names the
    file and the reason and exits with status 2 (a RecordError, printed as a message)."""
    n = 100
    lines = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        "Zero, 1/1/2000, Lab, 90",
        "ACCELERATION TIME SERIES IN UNITS OF G",
        f"NPTS=   {n}, DT=   .0100 SEC,",
    ]
    lines += ["".join(f"{0.0:15.7E}" for _ in range(5)) for _ in range(0, n, 5)]
    path = tmp_path / "ZERO-LAB090.AT2"
    path.write_text("\n".join(lines) + "\n")
    assert main(["record", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"cosim record: error: {path}: intensity measures undefined")
    assert "zero record" in captured.err and "Traceback" not in captured.err


def test_a_record_too_short_for_a_mean_period_shows_a_dash(tmp_path, capsys):
    """Ten samples 2 ms apart: the first frequency of their grid is 50 Hz, so no Fourier
    amplitude lies in T_m's band of 0.25–20 Hz. The table shows a dash and says why; the
    JSON holds null (it has no NaN), and the other measures are numbers."""
    dt, n = 0.002, 10
    values = 0.1 * np.sin(2 * np.pi * 60.0 * np.arange(n) * dt + 0.3)
    fields = [f"{v:15.7E}" for v in values]
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", "Short, 1/1/2000, Lab, 90",
             "ACCELERATION TIME SERIES IN UNITS OF G", f"NPTS=   {n}, DT=   .0020 SEC,"]
    lines += ["".join(fields[i : i + 5]) for i in range(0, n, 5)]
    path = tmp_path / "SHORT-LAB090.AT2"
    path.write_text("\n".join(lines) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0/0 on the way
        assert main(["record", str(path)]) == 0
        out = capsys.readouterr().out
        assert main(["record", str(path), "--json"]) == 0
        text = capsys.readouterr().out

    row = next(line for line in out.splitlines() if "SHORT-LAB090.AT2" in line).split()
    assert row[-1] == "–" and row[-2] == "50.00"
    assert "Tm –" in out

    def refuse(constant: str) -> None:
        raise AssertionError(f"JSON holds {constant}")

    (entry,) = json.loads(text, parse_constant=refuse)
    assert entry["mean_period_s"] is None and entry["fourier_peak_hz"] == 50.0
