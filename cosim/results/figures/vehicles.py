"""Fig. 6: car-body accelerations of the first and fifth vehicles (the last one of a shorter
train, see :func:`chosen_vehicles`), their derailment and offload factors, with the
comfort limits and safety thresholds drawn, and their wheelsets' lateral positions
relative to the rails beside a real wheel's flange clearance. Panels are lettered across
the rows, as the paper's caption reads: (a) first vehicle vertical, (b) second column
vertical, (c) first vehicle lateral, ..."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from cosim.results import metrics
from cosim.results.figures import style
from cosim.results.labels import legend_labels, record_caption
from cosim.results.metrics import static_loads
from cosim.results.reader import RunFile


def chosen_vehicles(runs: list[RunFile]) -> list[str]:
    """The first and the fifth vehicle (the last one when the train is shorter)."""
    groups = runs[0].vehicle_groups() if runs else []
    if not groups:
        return []
    second = groups[4] if len(groups) >= 5 else groups[-1]
    return [groups[0]] if second == groups[0] else [groups[0], second]


def vehicle_number(group: str) -> int:
    """``vehicle_05`` → 5."""
    return int(group.split("_")[1])


def vehicles_text(groups: list[str]) -> str:
    """``"vehicles 1 and 2"`` / ``"vehicle 1"``: the vehicles of :func:`chosen_vehicles`."""
    numbers = [str(vehicle_number(g)) for g in groups]
    if not numbers:
        return "no vehicle"
    if len(numbers) == 1:
        return f"vehicle {numbers[0]}"
    return "vehicles " + ", ".join(numbers[:-1]) + " and " + numbers[-1]


def panel_letter(row: int, col: int, columns: int) -> str:
    """Letter of the panel at (row, col), counted across the rows (a b / c d / ...)."""
    return "abcdefghijklmnopqrstuvwxyz"[row * columns + col]


def _max_over_wheels(factor: np.ndarray, on_bridge: np.ndarray) -> np.ndarray:
    """Largest factor over the wheels (columns) on the bridge per sample; NaN when none is
    on it. ``on_bridge`` broadcasts against ``factor`` (one column: per sample)."""
    masked = np.where(on_bridge, factor, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmax(masked, axis=1)


FLANGE_CLEARANCE_MM = (3.0, 9.0)
"""A wheel's flange clearance a side [mm], new to worn profiles: fig. 6 draws it beside the
wheelsets' positions, which the flangeless model does not bound."""


def peak_point_history(time_s: np.ndarray, values: np.ndarray, on: np.ndarray) -> np.ndarray:
    """History of the car-body point (column of ``values`` (n, 3)) holding the peak |value|
    while the vehicle is on the bridge (``on`` (n,)); NaN while it is off the bridge."""
    peak = metrics.peak_abs(time_s, values, on)
    column = peak.column if peak else 1
    return np.where(on, values[:, column], np.nan)


def plot_vehicle_response(runs: list[RunFile], path: Path, styles: dict | None = None) -> Path:
    """Fig. 6: rows vertical (normal to the canted track plane) / lateral car-body
    acceleration [m/s²], derailment factor Q/P and offload factor ΔP/P_static (largest over
    the wheels on the bridge), and the wheelsets' lateral position relative to the rails
    (largest |dy| over the wheelsets [mm], with the flange clearance the model leaves out);
    columns the vehicles of :func:`chosen_vehicles`; one line per run, drawn while the
    vehicle is on the bridge; panels lettered across the rows. The limit lines always lie
    inside the axes. ``styles``: a :func:`style.run_styles` mapping shared with figs. 4
    and 5."""
    groups = chosen_vehicles(runs)
    fig, axes = style.new_figure(5, len(groups), row_in=2.3)
    lines = list(zip(runs, style.styles_for(runs, styles), legend_labels(runs), strict=True))
    rows = (
        ("carbody_az", "vertical acceleration [m/s²]", metrics.VERTICAL_COMFORT_LIMIT_MPS2),
        ("carbody_ay", "lateral acceleration [m/s²]", metrics.LATERAL_COMFORT_LIMIT_MPS2),
        ("Q/P", "derailment factor Q/P [-]", metrics.DERAILMENT_LIMIT),
        ("dP/P", "offload factor ΔP/P [-]", metrics.OFFLOAD_LIMIT),
        ("dy", "wheelset |dy| [mm]", None),
    )
    for col, group in enumerate(groups):
        for row, (what, ylabel, limit) in enumerate(rows):
            ax = axes[row, col]
            for run, line, label in lines:
                if group not in run.vehicle_groups():
                    continue
                on = run.signal(f"{group}/on_bridge").astype(bool)
                if what.startswith("carbody"):
                    y = peak_point_history(run.time, run.signal(f"{group}/{what}"), on.any(axis=1))
                elif what == "dy":
                    if not run.has(f"{group}/wheelset_dy"):
                        continue
                    dy = np.abs(run.signal(f"{group}/wheelset_dy"))
                    y = _max_over_wheels(dy, on.any(axis=1)[:, None]) * 1e3
                elif what == "Q/P":
                    factor = metrics.derailment_factor(
                        run.signal(f"{group}/P"), run.signal(f"{group}/Q")
                    )
                    y = _max_over_wheels(factor, on)
                else:
                    P_static = static_loads(run, group)
                    if P_static is None:
                        continue
                    y = _max_over_wheels(
                        metrics.offload_factor(run.signal(f"{group}/P"), P_static), on
                    )
                ax.plot(run.time, y, linewidth=0.8, label=label, **line)
            symmetric = what.startswith("carbody")
            if limit is None and not any(np.isfinite(line.get_ydata()).any()
                                         for line in ax.lines):  # runs without the positions
                ax.set_xlim(axes[0, col].get_xlim())
                ax.text(0.5, 0.5, "no wheelset positions in these runs", ha="center",
                        va="center", transform=ax.transAxes, color="0.4")
            if limit is None:  # the wheelsets: the flange the model leaves out
                style.reference_lines(ax, FLANGE_CLEARANCE_MM,
                                      "flange clearance 3–9 mm (not modelled)")
            else:
                style.limit_lines(
                    ax, (limit, -limit) if symmetric else (limit,),
                    "comfort limit / safety threshold"
                )
            ax.set_ylabel(ylabel)
            letter = panel_letter(row, col, len(groups))
            style.panel(ax, letter, f"vehicle {vehicle_number(group)}")
        axes[-1, col].set_xlabel("time [s] (0: first vehicle enters the bridge)")
    entries = len(runs) + 2  # the runs, the limits, the flange clearance
    style.figure_legend(fig, axes[0, 0], columns=entries if entries <= 4 else 3,
                        also=[axes[-1, 0]])
    style.caption(
        fig,
        f"Car-body accelerations of {vehicles_text(groups)} (floor point with the peak), "
        "running-safety factors (largest over the wheels on the bridge)\n"
        "and the wheelsets' lateral position relative to the rails (largest over the "
        "wheelsets; the model has no flange)\n"
        "vertical: normal to the canted track plane, lateral: in it, both with their steady "
        "part in the curve",
        record_caption(runs),
    )
    return style.save(fig, path)
