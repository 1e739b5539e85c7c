"""Figures of one or more runs, laid out like Zeng & Dimitrakopoulos' figures 3–6.

:func:`plot_runs` writes the PNGs that apply to the given runs:

- ``fig3_ground_motion.png``: the ground motion of the first run with an earthquake, over
  that run's window (not the whole record);
- ``fig4_bridge_cases.png``: bridge midpoint displacements, one line per run;
- ``fig5_timing_study.png``: coupled runs with two or more earthquake start times;
- ``fig6_vehicles.png``: car-body accelerations, safety factors and wheelset positions of
  runs with vehicles.

A run has one line style in all of figs. 4–6 (:func:`style.run_styles` of all the runs).
:func:`figure_captions` describes the figures as drawn (the window of fig. 3, the vehicles
of fig. 6), for the report.
"""

from __future__ import annotations

from pathlib import Path

from cosim.results.figures import style
from cosim.results.figures.bridge import (
    has_bridge,
    plot_bridge_cases,
    plot_timing_study,
    timing_runs,
)
from cosim.results.figures.ground import (
    has_ground_motion,
    plot_ground_motion,
    resolution_hz,
    window_text,
)
from cosim.results.figures.vehicles import chosen_vehicles, plot_vehicle_response, vehicles_text
from cosim.results.reader import RunFile
from cosim.results.spectra import uniform_step

FIGURE_FILES = {
    "fig3": "fig3_ground_motion.png",
    "fig4": "fig4_bridge_cases.png",
    "fig5": "fig5_timing_study.png",
    "fig6": "fig6_vehicles.png",
}


def ground_run(runs: list[RunFile]) -> RunFile | None:
    """The run whose ground motion fig. 3 draws: the first with one."""
    return next((r for r in runs if has_ground_motion(r)), None)


def vehicle_runs(runs: list[RunFile]) -> list[RunFile]:
    """The runs fig. 6 draws: the coupled runs with vehicles, else every run with vehicles."""
    with_vehicles = [r for r in runs if r.vehicle_groups()]
    return [r for r in with_vehicles if r.case == "coupled"] or with_vehicles


def plot_runs(runs: list[RunFile], out_dir: str | Path) -> dict[str, Path]:
    """Write the figures that apply to ``runs`` into ``out_dir``; returns {figure: path}."""
    out = Path(out_dir)
    written: dict[str, Path] = {}
    styles = style.run_styles(runs)
    ground = ground_run(runs)
    if ground is not None:
        written["fig3"] = plot_ground_motion(ground, out / FIGURE_FILES["fig3"])
    with_bridge = [r for r in runs if has_bridge(r)]
    if with_bridge:
        written["fig4"] = plot_bridge_cases(with_bridge, out / FIGURE_FILES["fig4"],
                                            styles=styles)
    timing = timing_runs(with_bridge)
    if len({r.earthquake_start_s for r in timing}) >= 2:
        written["fig5"] = plot_timing_study(timing, out / FIGURE_FILES["fig5"], styles=styles)
    coupled = vehicle_runs(runs)
    if coupled:
        written["fig6"] = plot_vehicle_response(coupled, out / FIGURE_FILES["fig6"],
                                                styles=styles)
    return written


def figure_captions(runs: list[RunFile]) -> dict[str, str]:
    """Captions of the figures :func:`plot_runs` draws for ``runs``, naming what is drawn."""
    captions = {
        "fig4": "Bridge midpoint vertical and radial displacement for the analysis cases, "
        "with Fourier spectra of the runs under the earthquake.",
        "fig5": "Earthquake-timing study: bridge midpoint displacements for different "
        "earthquake start times.",
    }
    ground = ground_run(runs)
    if ground is not None:
        df = resolution_hz(ground.samples, uniform_step(ground.time))
        captions["fig3"] = (
            f"Ground acceleration components (U-D, N-S, E-W) during the {window_text(ground)} "
            f"of {ground.path.name}, not the whole record, and their Fourier spectra: the "
            f"peaks are those of the window, and the spectra resolve only Δf = {df:.2g} Hz "
            "(so the marked peak is not the record's predominant frequency; `cosim record "
            "--plot` draws the record)."
        )
    drawn = vehicle_runs(runs)
    if drawn:
        groups = chosen_vehicles(drawn)
        total = len(drawn[0].vehicle_groups())
        why = (
            "as the paper's first and fifth" if total >= 5
            else f"the first and the last of a train of {total}" if len(groups) > 1
            else "the only one"
        )
        captions["fig6"] = (
            f"Car-body accelerations of {vehicles_text(groups)} ({why}; vertical: normal to "
            "the canted track plane), the derailment and offload factors, with the comfort "
            "limits and safety thresholds, and the wheelsets' lateral position relative to "
            "the rails beside a real wheel's flange clearance (the model has no flange)."
        )
    return captions


__all__ = ["FIGURE_FILES", "figure_captions", "plot_runs"]
