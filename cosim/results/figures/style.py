"""Common look of the result figures: Agg rendering, sizes, captions, limit lines."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

CASE_STYLES = {
    "train-only": {"color": "tab:blue", "linestyle": "-"},
    "ec8-mass": {"color": "0.45", "linestyle": ":"},
    "coupled": {"color": "black", "linestyle": "-"},
}
"""Line style per analysis case, as in the paper's fig. 4 (blue solid, grey dotted, black)."""

EXTRA_STYLES = (
    {"color": "tab:orange", "linestyle": "--"},
    {"color": "tab:green", "linestyle": "-."},
    {"color": "tab:purple", "linestyle": (0, (5, 1, 1, 1, 1, 1))},
    {"color": "tab:brown", "linestyle": (0, (1, 1))},
    {"color": "tab:cyan", "linestyle": (0, (8, 2))},
    {"color": "tab:pink", "linestyle": (0, (3, 1, 1, 1))},
)
"""Styles of the runs beyond the first of a case (e.g. further earthquake start times),
cycled; none is the blue solid, grey dotted or black solid line of :data:`CASE_STYLES`."""

DPI = 120


def run_styles(runs: Sequence) -> dict[int, dict]:
    """One line style per run, the same in every figure that draws the run (figs. 4–6).

    The first run of each case (in the order given) gets the case's paper style
    (:data:`CASE_STYLES`); every other run, e.g. further earthquake start times of the
    coupled case, the next of :data:`EXTRA_STYLES`. Keys are ``id(run)``: compute the
    mapping once for all the runs of a report (:func:`cosim.results.figures.plot_runs`)
    and pass it to each figure, so that a run keeps its colour when a figure shows only
    some of the runs.
    """
    spare = itertools.cycle(EXTRA_STYLES)
    seen: set[str] = set()
    out: dict[int, dict] = {}
    for run in runs:
        case = getattr(run, "case", None)
        if case in CASE_STYLES and case not in seen:
            out[id(run)] = dict(CASE_STYLES[case])
        else:
            out[id(run)] = dict(next(spare))
        if case is not None:
            seen.add(case)
    return out


def styles_for(runs: Sequence, styles: dict[int, dict] | None) -> list[dict]:
    """The styles of ``runs`` from ``styles`` (a :func:`run_styles` mapping), or from
    :func:`run_styles` of ``runs`` alone when not given or a run is missing from it."""
    if styles is None or any(id(run) not in styles for run in runs):
        styles = run_styles(runs)
    return [dict(styles[id(run)]) for run in runs]


def new_figure(rows: int, cols: int, width_in: float = 11.0, row_in: float = 2.6) -> tuple:
    """A figure with a grid of axes (always a 2-D array) rendered by Agg."""
    fig = Figure(figsize=(width_in, row_in * rows + 0.9), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def caption(fig: Figure, title: str, record: str) -> None:
    """Figure title with the record label underneath (synthetic records say so)."""
    fig.suptitle(f"{title}\n{record}", fontsize=11)


def panel(ax: Axes, letter: str, title: str) -> None:
    """Panel title ``(a) title``."""
    ax.set_title(f"({letter}) {title}", fontsize=10, loc="left")
    ax.grid(True, linewidth=0.4, alpha=0.6)


def _horizontal_lines(ax: Axes, values: Sequence[float], label: str, color: str,
                      linestyle: str) -> None:
    """Horizontal lines at ``values`` inside the axes, one legend entry ``label``.

    ``axhline`` takes no part in autoscaling, so a line just beyond the data would sit on
    the frame or off the axes: the values are added to the y data limits first, so that the
    margins put every line inside the axes.
    """
    if values:
        ax.dataLim.update_from_data_y(np.asarray(values, dtype=float), ignore=False)
        ax.autoscale_view(scalex=False)
    for i, value in enumerate(values):
        ax.axhline(value, color=color, linestyle=linestyle, linewidth=1.0,
                   label=label if i == 0 else None)


def reference_lines(ax: Axes, values: Sequence[float], label: str) -> None:
    """Grey dotted horizontal lines at ``values`` (a quantity the model does not have, for
    comparison), inside the axes, one legend entry."""
    _horizontal_lines(ax, values, label, "0.4", ":")


def limit_lines(ax: Axes, values: Sequence[float], label: str) -> None:
    """Red dashed horizontal lines at the limit values, inside the axes, one legend
    entry."""
    _horizontal_lines(ax, values, label, "tab:red", "--")


def figure_legend(fig: Figure, ax: Axes, columns: int = 3,
                  also: Sequence[Axes] = ()) -> None:
    """One legend for the whole figure, below the panels, from the lines of ``ax`` and the
    entries of ``also`` not yet in it (by label)."""
    handles, labels = ax.get_legend_handles_labels()
    for other in also:
        for handle, label in zip(*other.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=columns, fontsize=9)


def save(fig: Figure, path: Path) -> Path:
    """Write the figure as PNG and return its path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path
