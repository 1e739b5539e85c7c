"""The AT2 reader on small files in both PEER header styles written by the tests."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.ground_motion.at2 import read_at2
from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2

VALUES_G = np.array([0.0015, -0.25, 0.125, 3.5e-4, -1.0e-5, 0.2, -0.0625])


def west2_text(values: np.ndarray, dt: str = ".0050", newline: str = "\r\n") -> str:
    """NGA-West2 layout: keyword header, E15.7 without leading zero, 5 a line."""
    fields = [f"{v:15.7E}".replace("0.", ".", 1) for v in values]
    rows = ["".join(fields[i : i + 5]) for i in range(0, len(fields), 5)]
    head = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        "Test event, 12/23/1972, Test station, 90",
        "ACCELERATION TIME SERIES IN UNITS OF G",
        f"NPTS=   {len(values)}, DT=   {dt} SEC,",
    ]
    return newline.join(head + rows) + newline


def west1_text(values: np.ndarray, newline: str = "\n") -> str:
    """NGA-West1 layout: values before labels on line 4, leading zeros."""
    fields = [f"{v:15.7E}" for v in values]
    rows = ["".join(fields[i : i + 5]) for i in range(0, len(fields), 5)]
    head = [
        "PEER STRONG MOTION DATABASE RECORD. PROCESSING BY PACIFIC ENGINEERING.",
        "TEST 12/23/72, STATION, 180",
        "ACCELERATION TIME HISTORY IN UNITS OF G",
        f"{len(values):5d}    0.0050    NPTS, DT",
    ]
    return newline.join(head + rows) + newline


@pytest.mark.parametrize(
    "text, style",
    [
        (west2_text(VALUES_G), "NGA-West2"),
        (west2_text(VALUES_G, newline="\n"), "NGA-West2"),
        (west1_text(VALUES_G), "NGA-West1"),
        (west1_text(VALUES_G, newline="\r\n"), "NGA-West1"),
    ],
)
def test_both_header_styles_and_line_ends_read_the_same_values(tmp_path, text, style):
    """Values are written with 7 significant digits; the values chosen are exact in that
    format, so the read values times g equal them to double round-off (rtol 1e-12)."""
    path = tmp_path / "rec.AT2"
    path.write_text(text, newline="")
    record = read_at2(path)
    assert record.header_style == style
    assert record.npts == VALUES_G.size
    assert record.dt_s == pytest.approx(0.005, rel=1e-12)
    np.testing.assert_allclose(
        record.acceleration_mps2, VALUES_G * STANDARD_GRAVITY_MPS2, rtol=1e-12, atol=0
    )
    np.testing.assert_allclose(record.times_s[-1], (VALUES_G.size - 1) * 0.005, rtol=1e-12)


def test_component_label_is_the_last_field_of_line_2(tmp_path):
    """Line 2 ends with the component ('90' in west2_text, '180' in west1_text)."""
    a, b = tmp_path / "a.AT2", tmp_path / "b.AT2"
    a.write_text(west2_text(VALUES_G), newline="")
    b.write_text(west1_text(VALUES_G), newline="")
    assert read_at2(a).component == "90"
    assert read_at2(b).component == "180"


def test_fortran_d_exponent_and_leading_zero_dt_are_accepted(tmp_path):
    """Some converters write D exponents and DT with a leading zero; both are plain numbers,
    read to the same values as the E form (rtol 1e-12)."""
    lines = west2_text(VALUES_G, dt="0.0050").split("\r\n")
    lines[4:] = [line.replace("E", "D") for line in lines[4:]]
    path = tmp_path / "d.AT2"
    path.write_text("\r\n".join(lines), newline="")
    record = read_at2(path)
    assert record.dt_s == pytest.approx(0.005, rel=1e-12)
    np.testing.assert_allclose(
        record.acceleration_mps2, VALUES_G * STANDARD_GRAVITY_MPS2, rtol=1e-12, atol=0
    )


def test_dt_before_npts_on_line_4_is_read(tmp_path):
    """``DT= .0050 SEC, NPTS= 7``, the keywords the other way round: the same record (it
    was refused as "DT missing")."""
    lines = west2_text(VALUES_G).split("\r\n")
    lines[3] = f"DT=   .0050 SEC, NPTS=   {VALUES_G.size},"
    path = tmp_path / "swapped.AT2"
    path.write_text("\r\n".join(lines), newline="")
    record = read_at2(path)
    assert record.npts == VALUES_G.size and record.dt_s == pytest.approx(0.005, rel=1e-12)
    np.testing.assert_allclose(record.acceleration_mps2, VALUES_G * STANDARD_GRAVITY_MPS2,
                               rtol=1e-12, atol=0)
