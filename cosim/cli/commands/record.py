"""Print the intensity measures of ground-motion records and draw them.

For each PEER AT2 file given, or for the embedded synthetic default record (``--synthetic``,
also when no file is given), prints NPTS, DT, PGA [g] and its time, PGV, the 5–95 % Arias
duration, the smoothed Fourier peak frequency and the mean period. ``--plot PNG`` draws the
layout of the paper's figure 3 (acceleration histories and Fourier spectra). Every file is
read and checked before anything is printed or drawn: a file that cannot be read, or whose
measures are undefined (every sample zero), is reported with its name (exit status 2).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from cosim.errors import RecordError
from cosim.ground_motion.components import orientation_from_label

if TYPE_CHECKING:
    from cosim.ground_motion.intensity import IntensityMeasures

COMMAND = "record"
HELP = "intensity measures (PGA, PGV, Arias duration, spectra) of AT2 records"

_SYNTHETIC_NAMES = ("E-W", "N-S", "U-D")


@dataclass(frozen=True)
class _Row:
    name: str
    source: str
    synthetic: bool
    samples: object
    dt_s: float
    measures: IntensityMeasures


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="*", type=Path, metavar="FILE", help="PEER .AT2 files")
    parser.add_argument(
        "--synthetic", action="store_true", help="the embedded synthetic default record"
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="seed of the synthetic record (default: embedded)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="draw the figure-3 layout")


def run(args: argparse.Namespace) -> int:
    rows = [_file_row(path) for path in args.files]
    if args.synthetic or not args.files:
        rows.extend(_synthetic_rows(args.seed))
    if args.json:
        print(json.dumps([_as_json(row) for row in rows], indent=2))
    else:
        print(_table(rows))
    if args.plot:
        _plot(rows, args.plot)
        print(f"figure {args.plot}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _file_row(path: Path) -> _Row:
    from cosim.ground_motion.at2 import read_at2  # here: scipy is slow to import
    from cosim.ground_motion.intensity import intensity_measures

    record = read_at2(path)
    name = f"{record.component}" if record.component else path.stem
    try:
        measures = intensity_measures(record.acceleration_mps2, record.dt_s)
    except ValueError as exc:  # e.g. the Arias duration of an all-zero record
        raise RecordError(str(path), f"intensity measures undefined: {exc}") from exc
    return _Row(
        name=name,
        source=path.name,
        synthetic=False,
        samples=record.acceleration_mps2,
        dt_s=record.dt_s,
        measures=measures,
    )


def _synthetic_rows(seed: int | None) -> list[_Row]:
    from cosim.ground_motion.intensity import intensity_measures  # here: slow imports
    from cosim.ground_motion.synthetic import SyntheticParameters, synthetic_motion

    parameters = SyntheticParameters() if seed is None else SyntheticParameters(seed=seed)
    motion = synthetic_motion(parameters)
    rows = []
    for column, name in enumerate(_SYNTHETIC_NAMES):
        samples = motion.acceleration_enu[:, column]
        rows.append(
            _Row(
                name=f"SYNTHETIC {name}",
                source=motion.sources[column],
                synthetic=True,
                samples=samples,
                dt_s=motion.dt_s,
                measures=intensity_measures(samples, motion.dt_s),
            )
        )
    return rows


def _finite_or_none(value: object) -> object:
    """``None`` for a non-finite float (JSON has no NaN), the value otherwise."""
    return None if isinstance(value, float) and not math.isfinite(value) else value


def _as_json(row: _Row) -> dict[str, object]:
    m = row.measures
    return {key: _finite_or_none(value) for key, value in {
        "component": row.name,
        "source": row.source,
        "synthetic": row.synthetic,
        "npts": m.npts,
        "dt_s": m.dt_s,
        "pga_g": m.pga_g,
        "pga_time_s": m.pga_time_s,
        "pgv_m_per_s": m.pgv_mps,
        "arias_intensity_m_per_s": m.arias_intensity_mps,
        "arias_duration_5_95_s": m.arias_duration_s,
        "fourier_peak_hz": m.fourier_peak_hz,
        "mean_period_s": m.mean_period_s,
    }.items()}


def _cell(value: float, spec: str) -> str:
    """``value`` formatted by ``spec`` (width included), or a dash of that width when it is
    not finite (a measure the record is too short or too weak to have)."""
    text = format(value, spec)
    width = spec.lstrip("<>^").split(".")[0]
    return text if math.isfinite(value) else format("–", f">{width}")


def _table(rows: list[_Row]) -> str:
    head = (
        f"{'component':<14} {'source':<32} {'NPTS':>6} {'DT [s]':>7} {'PGA [g]':>8} "
        f"{'at [s]':>7} {'PGV [cm/s]':>10} {'D5-95 [s]':>9} {'f_peak [Hz]':>11} {'Tm [s]':>7}"
    )
    lines = [head, "-" * len(head)]
    for row in rows:
        m = row.measures
        lines.append(
            f"{row.name:<14} {row.source:<32} {m.npts:>6d} {m.dt_s:>7.4f} {m.pga_g:>8.4f} "
            f"{m.pga_time_s:>7.3f} {100 * m.pgv_mps:>10.1f} {m.arias_duration_s:>9.2f} "
            f"{_cell(m.fourier_peak_hz, '>11.2f')} {_cell(m.mean_period_s, '>7.3f')}"
        )
    if any(not math.isfinite(row.measures.mean_period_s) for row in rows):
        lines.append("Tm –: the record has no Fourier amplitude in 0.25–20 Hz to average "
                     "(too short).")
    if any(row.synthetic for row in rows):
        lines.append("SYNTHETIC rows: generated motion, not a recorded earthquake.")
    return "\n".join(lines)


def _figure_order(row: _Row) -> int:
    orientation = orientation_from_label(row.name.split()[-1]) or orientation_from_label(
        Path(row.source).stem
    )
    if row.name.endswith("U-D") or (orientation and orientation.direction_enu[2] != 0.0):
        return 0
    if row.name.endswith("N-S") or (orientation and abs(orientation.direction_enu[1]) > 0.7):
        return 1
    return 2


def _plot(rows: list[_Row], path: Path) -> None:
    from cosim.results.figures.ground import PlottedComponent, plot_components

    ordered = sorted(rows, key=_figure_order)
    components = [
        PlottedComponent(f"{row.name} ({row.source})", row.samples, row.dt_s) for row in ordered
    ]
    synthetic = any(row.synthetic for row in rows)
    detail = ("Record: SYNTHETIC (generated, not recorded)" if synthetic
              else "Record: " + ", ".join(dict.fromkeys(Path(row.source).name for row in rows)))
    plot_components(components, path, "Ground acceleration and Fourier spectra", detail)
