"""Figures of a sweep summary: each numeric metric against each swept parameter.

One PNG per (metric, parameter) pair, named ``<metric>__vs__<parameter>.png``. With more
than one swept parameter, the completed cases are drawn as one line per combination of the
other parameters' values, so a product sweep shows a family of curves. Failed and pending
cases are left out; a metric or parameter that is not numeric is skipped.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from cosim.batch.record import COMPLETED
from cosim.batch.summary import SummaryTable, read_summary

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def _numeric(column: np.ndarray) -> bool:
    return column.dtype.kind in "fiub"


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
    for metric, values in table.metrics.items():
        if not _numeric(values):
            continue
        for x_key, x in table.parameters.items():
            if not _numeric(x):
                continue
            fig, ax = plt.subplots(figsize=(6.0, 4.0), layout="constrained")
            for label, (xs, ys) in summary_curves(table, metric, x_key).items():
                ax.plot(xs, ys, marker="o", label=label or None)
            ax.set_xlabel(x_key)
            ax.set_ylabel(metric)
            ax.set_title(f"{table.name}: {metric}")
            ax.grid(True, alpha=0.3)
            if len(table.parameters) > 1:
                ax.legend(fontsize="small")
            path = out / f"{_UNSAFE.sub('_', metric)}__vs__{_UNSAFE.sub('_', x_key)}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written
