"""Common look of the result figures: Agg rendering, sizes, captions, limit lines."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

CASE_STYLES = {
    "train-only": {"color": "tab:blue", "linestyle": "-"},
    "ec8-mass": {"color": "0.45", "linestyle": ":"},
    "coupled": {"color": "black", "linestyle": "-"},
}
"""Line style per analysis case, as in the paper's fig. 4 (blue solid, grey dotted, black)."""

TIMING_STYLES = ("-", "--", "-.", ":")
"""Line styles of successive earthquake start times (fig. 5 and 6)."""

DPI = 120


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


def limit_lines(ax: Axes, values: Sequence[float], label: str) -> None:
    """Red dashed horizontal lines at the limit values, one legend entry."""
    for i, value in enumerate(values):
        ax.axhline(
            value, color="tab:red", linestyle="--", linewidth=1.0, label=label if i == 0 else None
        )


def figure_legend(fig: Figure, ax: Axes, columns: int = 3) -> None:
    """One legend for the whole figure, below the panels, from the lines of ``ax``."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=columns, fontsize=9)


def save(fig: Figure, path: Path) -> Path:
    """Write the figure as PNG and return its path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path
