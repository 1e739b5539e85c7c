"""Reader of PEER NGA ``.AT2`` acceleration files (NGA-West1 and NGA-West2 header styles).

An AT2 file has four header lines and then the acceleration values in g, several a line::

    PEER NGA STRONG MOTION DATABASE RECORD
    Managua Nicaragua-02, 12/23/1972, Managua ESSO, 90
    ACCELERATION TIME SERIES IN UNITS OF G
    NPTS=   9577, DT=   .0050 SEC,

NGA-West1 files write line 4 with the values before the labels, ``11000    0.0050    NPTS, DT``.
The reader accepts both, tolerates CRLF line ends, and refuses anything it cannot trust with a
:class:`cosim.errors.RecordError` naming the file and the line: a units line that is not
acceleration in g, NPTS or DT missing or not positive, a value that is not a number, NaN or
infinite, an absolute value above 5 g, fewer values than NPTS (a truncated file) or more.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.errors import RecordError
from cosim.ground_motion.units import ABSURD_ACCELERATION_G, STANDARD_GRAVITY_MPS2

HEADER_LINES = 4
"""Number of header lines before the first value."""

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?"
_WEST2 = re.compile(rf"NPTS\s*=\s*(?P<npts>{_NUMBER})(?:.*?DT\s*=\s*(?P<dt>{_NUMBER}))?", re.I)
_WEST2_DT_ONLY = re.compile(rf"DT\s*=\s*(?P<dt>{_NUMBER})", re.I)
_WEST2_DT_FIRST = re.compile(rf"DT\s*=\s*(?P<dt>{_NUMBER}).*?NPTS\s*=\s*(?P<npts>{_NUMBER})",
                             re.I)
_WEST1 = re.compile(rf"^\s*(?P<npts>{_NUMBER})\s+(?P<dt>{_NUMBER})\s+NPTS\s*,\s*DT", re.I)
_WEST1_NPTS_ONLY = re.compile(rf"^\s*(?P<npts>{_NUMBER})\s+NPTS\b", re.I)
_VALUE = re.compile(rf"{_NUMBER}|[-+]?(?:nan|inf|infinity)", re.I)
_LINE_END = re.compile(r"\r\n|\r|\n")


@dataclass(frozen=True)
class AccelerationRecord:
    """One component of a recorded ground acceleration, read from an AT2 file.

    Attributes
    ----------
    path
        The file it was read from.
    title
        Header line 1 (the data source).
    event
        Header line 2 (event, date, station, component).
    component
        The component label: the last comma-separated field of line 2 (``"90"``, ``"180"``,
        ``"DWN"``), or ``""`` when line 2 has none.
    dt_s
        Sampling interval [s].
    acceleration_mps2
        Acceleration samples [m/s²], shape (npts,), sample k at time k·dt_s. Positive in the
        sense the component label names (for PEER files, toward the azimuth or down for DWN).
    header_style
        ``"NGA-West2"`` or ``"NGA-West1"``.
    """

    path: Path
    title: str
    event: str
    component: str
    dt_s: float
    acceleration_mps2: np.ndarray = field(repr=False)
    header_style: str

    @property
    def npts(self) -> int:
        """Number of samples."""
        return int(self.acceleration_mps2.size)

    @property
    def times_s(self) -> np.ndarray:
        """Sample times [s] from 0, shape (npts,), computed on the integer grid k·dt_s."""
        return np.arange(self.npts) * self.dt_s


def read_at2(path: str | Path) -> AccelerationRecord:
    """Read and check one PEER NGA AT2 acceleration file.

    Parameters
    ----------
    path
        The ``.AT2`` file; values in g, either header style.

    Returns
    -------
    AccelerationRecord
        The samples converted to m/s² (g = 9.80665 m/s²).

    Raises
    ------
    RecordError
        When the file cannot be read or fails any check; the message names the file and the
        line (1-based) of the problem.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RecordError(str(path), f"cannot read the file ({exc.strerror or exc})") from exc
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise RecordError(str(path), "not a text file (non-ASCII byte)", line) from exc
    lines = _LINE_END.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    if len(lines) < HEADER_LINES:
        raise RecordError(
            str(path),
            f"truncated header: {len(lines)} line(s), an AT2 file has {HEADER_LINES}",
            max(len(lines), 1),
        )
    _check_units_line(path, lines[2])
    npts, dt_s, style = _parse_count_and_step(path, lines[3])
    values_g = _parse_values(path, lines, npts)
    return AccelerationRecord(
        path=path,
        title=lines[0].strip(),
        event=lines[1].strip(),
        component=_component_label(lines[1]),
        dt_s=dt_s,
        acceleration_mps2=values_g * STANDARD_GRAVITY_MPS2,
        header_style=style,
    )


def _check_units_line(path: Path, line: str) -> None:
    words = line.upper()
    if "ACCELERATION" not in words or not re.search(r"UNITS\s+OF\s+G\b", words):
        raise RecordError(
            str(path),
            f"line 3 must state acceleration in units of g, found {line.strip()!r}",
            3,
        )


def _parse_count_and_step(path: Path, line: str) -> tuple[int, float, str]:
    text = line.strip()
    match = _WEST1.search(line)
    style = "NGA-West1"
    if match is None:
        match = _WEST2.search(line)
        style = "NGA-West2"
        if match is None or match.group("dt") is None:  # keywords the other way round
            match = _WEST2_DT_FIRST.search(line) or match
    if match is None or match.group("dt") is None:
        if match is not None or _WEST1_NPTS_ONLY.search(line):
            raise RecordError(str(path), f"DT missing in {text!r}", 4)
        if _WEST2_DT_ONLY.search(line):
            raise RecordError(str(path), f"NPTS missing in {text!r}", 4)
        raise RecordError(str(path), f"NPTS and DT not found in {text!r}", 4)
    npts_value = float(match.group("npts"))
    dt_s = float(match.group("dt").replace("D", "E").replace("d", "e"))
    if npts_value != int(npts_value) or npts_value < 1:
        raise RecordError(str(path), f"NPTS must be a positive integer, found {npts_value:g}", 4)
    if not np.isfinite(dt_s) or dt_s <= 0.0:
        raise RecordError(str(path), f"DT must be positive, found {dt_s:g} s", 4)
    return int(npts_value), dt_s, style


def _parse_values(path: Path, lines: list[str], npts: int) -> np.ndarray:
    values = np.empty(npts)
    count = 0
    last_line = HEADER_LINES
    for index in range(HEADER_LINES, len(lines)):
        tokens = lines[index].split()
        if not tokens:
            continue
        number = index + 1
        last_line = number
        for token in tokens:
            if _VALUE.fullmatch(token) is None:
                raise RecordError(str(path), f"value {token!r} is not a number", number)
            value = float(token.replace("D", "E").replace("d", "e"))
            if not np.isfinite(value):
                raise RecordError(str(path), f"value {token!r} is not finite", number)
            if abs(value) > ABSURD_ACCELERATION_G:
                raise RecordError(
                    str(path),
                    f"value {value:g} g exceeds {ABSURD_ACCELERATION_G:g} g in magnitude",
                    number,
                )
            if count == npts:
                raise RecordError(
                    str(path), f"more values than NPTS = {npts} declared on line 4", number
                )
            values[count] = value
            count += 1
    if count < npts:
        raise RecordError(
            str(path),
            f"file ends after {count} values but line 4 declares NPTS = {npts} "
            "(truncated file or wrong NPTS)",
            last_line,
        )
    return values


def _component_label(event_line: str) -> str:
    fields = [f.strip() for f in event_line.split(",")]
    return fields[-1] if len(fields) > 1 else ""
