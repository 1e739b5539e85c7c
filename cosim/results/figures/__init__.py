"""Figures of one or more runs, laid out like Zeng & Dimitrakopoulos' figures 3–6.

:func:`plot_runs` writes the PNGs that apply to the given runs:

- ``fig3_ground_motion.png``: the ground motion of the first run with an earthquake;
- ``fig4_bridge_cases.png``: bridge midpoint displacements, one line per run;
- ``fig5_timing_study.png``: coupled runs with two or more earthquake start times;
- ``fig6_vehicles.png``: car-body accelerations and safety factors of runs with vehicles.
"""

from __future__ import annotations

from pathlib import Path

from cosim.results.figures.bridge import (
    has_bridge,
    plot_bridge_cases,
    plot_timing_study,
    timing_runs,
)
from cosim.results.figures.ground import has_ground_motion, plot_ground_motion
from cosim.results.figures.vehicles import plot_vehicle_response
from cosim.results.reader import RunFile

FIGURE_FILES = {
    "fig3": "fig3_ground_motion.png",
    "fig4": "fig4_bridge_cases.png",
    "fig5": "fig5_timing_study.png",
    "fig6": "fig6_vehicles.png",
}


def plot_runs(runs: list[RunFile], out_dir: str | Path) -> dict[str, Path]:
    """Write the figures that apply to ``runs`` into ``out_dir``; returns {figure: path}."""
    out = Path(out_dir)
    written: dict[str, Path] = {}
    with_ground = [r for r in runs if has_ground_motion(r)]
    if with_ground:
        written["fig3"] = plot_ground_motion(with_ground[0], out / FIGURE_FILES["fig3"])
    with_bridge = [r for r in runs if has_bridge(r)]
    if with_bridge:
        written["fig4"] = plot_bridge_cases(with_bridge, out / FIGURE_FILES["fig4"])
    timing = timing_runs(with_bridge)
    if len({r.earthquake_start_s for r in timing}) >= 2:
        written["fig5"] = plot_timing_study(timing, out / FIGURE_FILES["fig5"])
    with_vehicles = [r for r in runs if r.vehicle_groups()]
    if with_vehicles:
        coupled = [r for r in with_vehicles if r.case == "coupled"] or with_vehicles
        written["fig6"] = plot_vehicle_response(coupled, out / FIGURE_FILES["fig6"])
    return written


__all__ = ["FIGURE_FILES", "plot_runs"]
