"""Figures of a sweep summary: each numeric metric against each swept parameter.

One PNG per (metric, parameter) pair, named ``<metric>__vs__<parameter>.png``. With more
than one swept parameter, the completed cases are drawn as one line per combination of the
other parameters' values, so a product sweep shows a family of curves. Failed and pending
cases are left out, and the title counts them; a metric or parameter that is not numeric is
skipped, and so are the bookkeeping entries of the run metrics (where a peak was found:
sample index, column, wheel, wheelset; its limit, drawn as a dashed line in the peak's
figure instead) and the signed copy of a peak drawn as its magnitude. Axis labels carry
the unit the key's name gives (``_m``, ``_s``, ``_hz``, ``_mps2``, ``_kmh``; car-body
accelerations in m/s²).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from cosim.batch.record import COMPLETED
from cosim.batch.summary import SummaryTable, key_unit, read_summary

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def _numeric(column: np.ndarray) -> bool:
    return column.dtype.kind in "fiub"


#: Last name parts of run-metric entries that say where or against what a peak was found
_BOOKKEEPING = frozenset({"index", "column", "wheel", "wheelset", "change_wheelset", "limit",
                          "limit_mps2", "metrics_version"})

#: A signed peak and the names of the magnitude drawn in its place
_SIGNED = {"value": ("abs",), "value_m": ("peak_m", "max_abs_m")}


def _drawn(metric: str, metrics: dict) -> bool:
    """Whether a figure of ``metric`` says something: not bookkeeping, not the signed copy
    of a magnitude that is drawn."""
    group, _, name = metric.rpartition(".")
    if name in _BOOKKEEPING:
        return False
    return not any(f"{group}.{twin}" in metrics for twin in _SIGNED.get(name, ()))


def axis_label(key: str) -> str:
    """``key [unit]``, with the unit its name gives (:func:`key_unit`), or the key alone."""
    unit = key_unit(key)
    return f"{key} [{unit}]" if unit else key


def _limit(table: SummaryTable, metric: str) -> float | None:
    """The limit the run metrics give with a peak (the same in every completed case)."""
    group = metric.rpartition(".")[0]
    done = np.array(table.status) == COMPLETED
    for name in ("limit", "limit_mps2"):
        column = table.metrics.get(f"{group}.{name}")
        if column is not None and _numeric(column) and done.any():
            values = np.unique(column[done].astype(float))
            if len(values) == 1 and np.isfinite(values[0]):
                return float(values[0])
    return None


def _label(table: SummaryTable, key: str, i: int) -> str:
    value = table.parameters[key][i]
    text = f"{value:g}" if _numeric(table.parameters[key]) else str(value)
    return f"{key.rpartition('.')[2]}={text}"


def summary_curves(table: SummaryTable, metric: str, x_key: str,
                   ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The lines of one figure: ``{label: (parameter values, metric values)}``.

    Only completed cases count; each line holds the cases sharing the values of the other
    swept parameters (its label, ``""`` when ``x_key`` is the only one), sorted by
    ``x_key``.
    """
    x, y = table.parameters[x_key], table.metrics[metric]
    done = np.flatnonzero(np.array(table.status) == COMPLETED)
    others = [k for k in table.parameters if k != x_key]
    groups: dict[str, list[int]] = {}
    for i in done:
        groups.setdefault(", ".join(_label(table, k, i) for k in others), []).append(int(i))
    curves = {}
    for label, rows in groups.items():
        ordered = np.array(rows)[np.argsort(x[rows], kind="stable")]
        curves[label] = (x[ordered].astype(float), y[ordered].astype(float))
    return curves


def plot_summary(summary_path: str | Path, out_dir: str | Path) -> list[Path]:
    """Draw each metric of a sweep summary against each swept parameter.

    Parameters
    ----------
    summary_path
        A ``summary.h5`` written by a sweep.
    out_dir
        Folder for the PNG files (created).

    Returns
    -------
    list of Path
        The files written, metric by metric.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = read_summary(summary_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    left_out = int(np.sum(np.array(table.status) != COMPLETED))
    note = f" ({left_out} of {len(table.status)} cases not completed, left out)" if left_out else ""
    for metric, values in table.metrics.items():
        if not _numeric(values) or not _drawn(metric, table.metrics):
            continue
        limit = _limit(table, metric)
        for x_key, x in table.parameters.items():
            if not _numeric(x):
                continue
            fig, ax = plt.subplots(figsize=(6.0, 4.0), layout="constrained")
            for label, (xs, ys) in summary_curves(table, metric, x_key).items():
                ax.plot(xs, ys, marker="o", label=label or None)
            if limit is not None:
                ax.axhline(limit, color="tab:red", linestyle="--", linewidth=1.0,
                           label=f"limit {limit:g}")
            ax.set_xlabel(axis_label(x_key))
            ax.set_ylabel(axis_label(metric))
            ax.set_title(f"{table.name}: {metric}{note}", fontsize="medium")
            ax.grid(True, alpha=0.3)
            if len(table.parameters) > 1 or limit is not None:
                ax.legend(fontsize="small")
            path = out / f"{_UNSAFE.sub('_', metric)}__vs__{_UNSAFE.sub('_', x_key)}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written
