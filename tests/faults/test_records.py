"""Malformed ground-motion records are refused with the file and the line; nothing starts.

Every case takes a valid AT2 text (one written here in each PEER header style, and a copy of
the shared RSN96 E–W record made in tmp_path when ../shared is there), breaks it in one way,
and checks that :func:`read_at2`, :meth:`GroundMotion.from_files` and ``cosim record`` refuse
it with a :class:`RecordError` that names the file and the line of the fault.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import RecordError
from cosim.ground_motion.at2 import read_at2
from cosim.ground_motion.motion import GroundMotion

NPTS = 1203  # not a multiple of 5: the last line is partial, as in PEER files


def written_lines(style: str) -> list[str]:
    """A valid record in the given header style (NGA-West2 or NGA-West1)."""
    values = 0.2 * np.sin(np.arange(NPTS) * 0.05) * np.exp(-np.arange(NPTS) / 600)
    if style == "NGA-West2":
        fields = [f"{v:15.7E}".replace("0.", ".", 1) for v in values]
        head = [
            "PEER NGA STRONG MOTION DATABASE RECORD",
            "Test, 1/1/2000, Station, 90",
            "ACCELERATION TIME SERIES IN UNITS OF G",
            f"NPTS=   {NPTS}, DT=   .0050 SEC,",
        ]
    else:
        fields = [f"{v:15.7E}" for v in values]
        head = [
            "PEER STRONG MOTION DATABASE RECORD",
            "TEST 01/01/00, STATION, 90",
            "ACCELERATION TIME HISTORY IN UNITS OF G",
            f"{NPTS:5d}    0.0050    NPTS, DT",
        ]
    return head + ["".join(fields[i : i + 5]) for i in range(0, NPTS, 5)]


def west1_header(npts: int, dt: str = "0.0050") -> str:
    return f"{npts:5d}    {dt}    NPTS, DT"


def replace_token(lines: list[str], line_no: int, token: str) -> list[str]:
    """Replace the second value on 1-based line ``line_no`` by ``token``."""
    out = list(lines)
    parts = out[line_no - 1].split()
    parts[1] = token
    out[line_no - 1] = "   ".join(parts)
    return out


def cut_inside_exponent(line: str) -> str:
    """The line cut just after the exponent sign of its second value (``-.28E-``)."""
    first, second = line.split()[:2]
    return f"  {first}  {second[: second.upper().index('E') + 2]}"


def npts_of(lines: list[str]) -> int:
    return sum(len(line.split()) for line in lines[4:])


def is_west1(lines: list[str]) -> bool:
    return "NPTS, DT" in lines[3]


def header_dt(lines: list[str], dt: str | None) -> list[str]:
    out = list(lines)
    n = npts_of(lines)
    if is_west1(lines):
        out[3] = west1_header(n, dt) if dt is not None else f"{n:5d}    NPTS"
    else:
        out[3] = f"NPTS=   {n}, DT=   {dt} SEC," if dt is not None else f"NPTS=   {n},"
    return out


def header_npts(lines: list[str], n: int) -> list[str]:
    out = list(lines)
    out[3] = west1_header(n) if is_west1(lines) else f"NPTS=   {n}, DT=   .0050 SEC,"
    return out


Mutation = Callable[[list[str]], tuple[list[str], int | None, str]]
"""Returns the broken lines, the line the error must name (None: last line), a message part."""

CASES: dict[str, Mutation] = {
    "truncated after a whole line": lambda L: (L[: len(L) // 2], len(L) // 2, "truncated"),
    "truncated inside a value": lambda L: (
        [*L[: len(L) // 2], cut_inside_exponent(L[len(L) // 2])],
        len(L) // 2 + 1,
        "not a number",
    ),
    "NPTS larger than the count": lambda L: (header_npts(L, npts_of(L) + 1), len(L), "NPTS"),
    "more values than NPTS": lambda L: (
        [*L, "   .1000000E-02"],
        len(L) + 1,
        "more values than NPTS",
    ),
    "non-numeric value": lambda L: (replace_token(L, 100, "-.15O7630E-02"), 100, "not a number"),
    "velocity units line": lambda L: (
        [*L[:2], "VELOCITY TIME SERIES IN UNITS OF CM/SEC", *L[3:]],
        3,
        "units of g",
    ),
    "acceleration in cm/s2": lambda L: (
        [*L[:2], "ACCELERATION TIME SERIES IN UNITS OF CM/SEC/SEC", *L[3:]],
        3,
        "units of g",
    ),
    "DT missing": lambda L: (header_dt(L, None), 4, "DT missing"),
    "DT zero": lambda L: (header_dt(L, "0.0000" if is_west1(L) else ".0000"), 4, "DT must be"),
    "NaN value": lambda L: (replace_token(L, 200, "NaN"), 200, "not finite"),
    "infinite value": lambda L: (replace_token(L, 210, "-Infinity"), 210, "not finite"),
    "digit separator": lambda L: (replace_token(L, 120, ".1_507630E-02"), 120, "not a number"),
    "two values run together": lambda L: (
        replace_token(L, 130, "-.1517630E-02-.1519614E-02"), 130, "not a number"
    ),
    "absurd value": lambda L: (replace_token(L, 150, ".6000000E+01"), 150, "exceeds 5 g"),
    "negative absurd value": lambda L: (replace_token(L, 151, "-.5100000E+01"), 151, "exceeds"),
    "header cut short": lambda L: (L[:2], 2, "truncated header"),
}


@pytest.fixture(params=["NGA-West2", "NGA-West1", "shared RSN96"])
def valid_lines(request) -> list[str]:
    if request.param == "shared RSN96":
        folder: Path = request.getfixturevalue("managua_dir")
        text = (folder / "RSN96_MANAGUA_B-ESO090.AT2").read_text()
        return text.splitlines()
    return written_lines(request.param)


def write(path: Path, lines: list[str]) -> Path:
    path.write_text("\r\n".join(lines) + "\r\n", newline="")
    return path


def test_valid_texts_are_accepted(tmp_path, valid_lines):
    """The unbroken texts read cleanly, so every refusal below is due to its one fault."""
    record = read_at2(write(tmp_path / "ok.AT2", valid_lines))
    assert record.npts == npts_of(valid_lines)


@pytest.mark.parametrize("case", list(CASES))
def test_malformed_record_is_refused_naming_file_and_line(tmp_path, valid_lines, case):
    lines, line_no, words = CASES[case](valid_lines)
    path = write(tmp_path / "broken.AT2", lines)
    with pytest.raises(RecordError) as info:
        read_at2(path)
    error = info.value
    assert error.path == str(path)
    assert error.line == line_no
    assert str(path) in str(error) and f"line {line_no}" in str(error)
    assert words.lower() in str(error).lower()


@pytest.mark.parametrize("case", ["NaN value", "DT zero", "velocity units line"])
def test_nothing_starts_when_one_component_is_bad(tmp_path, case, capsys):
    """A three-component motion with one bad file is refused as a whole, and ``cosim
    record`` exits with status 2 before printing or drawing anything."""
    good = [write(tmp_path / f"good{i}.AT2", written_lines("NGA-West2")) for i in range(2)]
    bad_lines, line_no, _ = CASES[case](written_lines("NGA-West2"))
    bad = write(tmp_path / "bad-ESODWN.AT2", bad_lines)
    with pytest.raises(RecordError, match=f"line {line_no}"):
        GroundMotion.from_files([*good, bad])
    png = tmp_path / "fig.png"
    status = main(["record", str(good[0]), str(bad), "--plot", str(png)])
    captured = capsys.readouterr()
    assert status == 2
    assert captured.out == ""
    assert str(bad) in captured.err and f"line {line_no}" in captured.err
    assert not png.exists()


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(RecordError, match="cannot read"):
        read_at2(tmp_path / "absent.AT2")


def test_binary_file_is_refused(tmp_path):
    path = tmp_path / "binary.AT2"
    path.write_bytes(b"PEER\r\n\xff\xfe\x00junk")
    with pytest.raises(RecordError, match="line 2"):
        read_at2(path)
