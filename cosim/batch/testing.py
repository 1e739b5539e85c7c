"""Case runners for testing and measuring the sweep machinery without FMUs.

Each follows the case runner contract of :mod:`cosim.batch.case` and writes a small result
file (:func:`write_metrics_file`; HDF5 with ``layout = "cosim-batch-test-result"``, root
``status = "completed"`` and the metrics as attributes of a ``metrics`` group), which
:func:`read_metrics_file` reads back as a metrics reader would.

- :func:`passage_runner`: closed-form train-passage quantities of the scenario
  (deterministic, instant); rejects an earthquake that starts after the train has left.
- :func:`slow_passage_runner`: the same after :data:`SLOW_CASE_S` seconds of waiting; it
  first notes its process id and case in ``runs.log`` of the sweep folder, so a test can
  kill the worker running it and count how often each case started.
- :func:`crashing_passage_runner`: kills its worker process for a negative earthquake start
  time, every time, like an FMU that crashes the process.
- :func:`oscillator_runner`: CPU-bound, shaped like a real case: implicit Newmark time
  stepping of a multi-degree-of-freedom structure under a sinusoidal ground acceleration,
  over the scenario's analysis window at its macro step, with a fixed number of
  fixed-point iterations per step as a coupling loop would do.
"""

from __future__ import annotations

import math
import os
import signal
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import scipy.linalg

from cosim.scenario.config import Scenario, load_scenario

LAYOUT = "cosim-batch-test-result"
SLOW_CASE_S = 2.0
"""Duration of one case of :func:`slow_passage_runner` [s]."""

AXLE_SPAN_M = 20.5
"""First to last axle of a Pioneer vehicle [m] (bogie semi-spacing 9 m + semi-wheelbase
1.25 m, twice; Antolín et al. 2013)."""

RUNS_LOG = "runs.log"


def write_metrics_file(path: str | Path, metrics: Mapping[str, float],
                       history: np.ndarray | None = None) -> None:
    """Write the test result format: status, metrics as attributes, an optional history."""
    with h5py.File(path, "w") as h5:
        h5.attrs["layout"] = LAYOUT
        h5.attrs["status"] = "completed"
        group = h5.create_group("metrics")
        for name, value in metrics.items():
            group.attrs[name] = value
        if history is not None:
            h5.create_dataset("history", data=history)


def read_metrics_file(path: str | Path) -> dict[str, Any]:
    """The metrics of a file written by :func:`write_metrics_file`."""
    with h5py.File(path, "r") as h5:
        if h5.attrs.get("layout") != LAYOUT:
            raise ValueError(f"{path}: not a test result file")
        return {name: value.item() if hasattr(value, "item") else value
                for name, value in h5["metrics"].attrs.items()}


def passage_metrics(scenario: Scenario) -> dict[str, float]:
    """Closed-form passage quantities of a scenario.

    Returns
    -------
    dict
        ``first_vehicle_on_bridge_s``: time from the first axle entering to the first
        vehicle's last axle leaving, (L + axle span)/v [s] (6.82 s in the paper at
        120 km/h); ``train_on_bridge_s``: the same for the whole train [s];
        ``front_at_earthquake_m``: distance of the front axle from the bridge start when the
        earthquake starts, v·t_eq [m]; ``span_at_earthquake``: the 1-based span that axle is
        on (0 before the bridge, n+1 after it).

    Raises
    ------
    ValueError
        The earthquake starts after the last vehicle has left the bridge.
    """
    v = scenario.speed_mps
    length = scenario.bridge.length_m
    train = (scenario.train.vehicles - 1) * scenario.train.spacing_m + AXLE_SPAN_M
    on_bridge = (length + train) / v
    start = scenario.earthquake.start_s
    if start > on_bridge:
        raise ValueError(f"earthquake.start_s = {start} s is after the train left the bridge "
                         f"({on_bridge:.3f} s)")
    front = v * start
    edges = np.cumsum((0.0, *scenario.bridge.spans_m))
    span = int(np.searchsorted(edges, front, side="right")) if front >= 0 else 0
    return {
        "first_vehicle_on_bridge_s": (length + AXLE_SPAN_M) / v,
        "train_on_bridge_s": on_bridge,
        "front_at_earthquake_m": front,
        "span_at_earthquake": float(min(span, len(scenario.bridge.spans_m) + 1)),
    }


def passage_runner(scenario_path: Path, result_path: Path) -> None:
    """Case runner: :func:`passage_metrics` written to the test result format."""
    write_metrics_file(result_path, passage_metrics(load_scenario(scenario_path)))


def note_start(scenario_path: Path) -> None:
    """Append ``"<case id> <pid>"`` to ``runs.log`` in the sweep folder (one write)."""
    log = Path(scenario_path).resolve().parent.parent / RUNS_LOG
    fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, f"{Path(scenario_path).stem} {os.getpid()}\n".encode())
    finally:
        os.close(fd)


def read_runs_log(out_dir: str | Path) -> list[tuple[str, int]]:
    """The ``(case id, pid)`` lines of ``runs.log``, in start order."""
    path = Path(out_dir) / RUNS_LOG
    if not path.exists():
        return []
    rows = [line.split() for line in path.read_text().splitlines() if line.strip()]
    return [(case, int(pid)) for case, pid in rows]


def slow_passage_runner(scenario_path: Path, result_path: Path) -> None:
    """Case runner: :func:`passage_runner` after :data:`SLOW_CASE_S` s (noted in runs.log)."""
    note_start(scenario_path)
    time.sleep(SLOW_CASE_S)
    passage_runner(scenario_path, result_path)


def crashing_passage_runner(scenario_path: Path, result_path: Path) -> None:
    """Case runner: kills its own process (as a crashing FMU would) for a negative
    ``earthquake.start_s``, else :func:`passage_runner`."""
    note_start(scenario_path)
    if load_scenario(scenario_path).earthquake.start_s < 0:
        os.kill(os.getpid(), signal.SIGKILL)
    passage_runner(scenario_path, result_path)


def oscillator_response(scenario: Scenario, dofs: int = 60, iterations: int = 3,
                        ) -> tuple[np.ndarray, dict[str, float]]:
    """Newmark (average acceleration) response of a shear-building chain to ground shaking.

    A fixed-free chain of ``dofs`` unit masses [kg] and equal springs tuned to a first
    frequency of 1.5 Hz (ω1 = 2·sqrt(k)·sin(π/(2(2n+1)))), 2 % Rayleigh damping in the first
    mode, under a 2.3 Hz sine ground acceleration of
    0.25·g·scale starting at ``earthquake.start_s``, integrated over the train's passage at
    ``solver.step_s``. Each step repeats the solve ``iterations`` times with the same right
    side, like the fixed-point loop of an implicit coupling.

    Returns
    -------
    history : ndarray, shape (n_steps + 1,)
        Top displacement relative to the ground [m].
    metrics : dict
        ``peak_top_displacement_m`` and ``steps``.
    """
    h = scenario.solver.step_s
    duration = passage_metrics(scenario)["train_on_bridge_s"]
    n_steps = math.ceil(duration / h)
    omega1 = 2 * math.pi * 1.5
    k = (omega1 / (2 * math.sin(math.pi / (2 * (2 * dofs + 1))))) ** 2  # fixed-free chain
    stiffness = k * (2 * np.eye(dofs) - np.eye(dofs, k=1) - np.eye(dofs, k=-1))
    stiffness[-1, -1] = k
    mass = np.eye(dofs)
    a0, a1 = 0.02 * omega1, 0.02 / omega1
    damping = a0 * mass + a1 * stiffness
    beta, gamma = 0.25, 0.5
    effective = stiffness + gamma / (beta * h) * damping + mass / (beta * h * h)
    lu = scipy.linalg.lu_factor(effective)
    u, v, a = np.zeros(dofs), np.zeros(dofs), np.zeros(dofs)
    ones = np.ones(dofs)
    history = np.empty(n_steps + 1)
    history[0] = 0.0
    amplitude = 0.25 * 9.81 * scenario.earthquake.scale
    start = scenario.earthquake.start_s
    for step in range(1, n_steps + 1):
        t = step * h
        ag = amplitude * math.sin(2 * math.pi * 2.3 * (t - start)) if t >= start else 0.0
        rhs0 = (-ag * ones + mass @ (u / (beta * h * h) + v / (beta * h)
                                     + (0.5 / beta - 1) * a)
                + damping @ (gamma / (beta * h) * u + (gamma / beta - 1) * v
                             + h * (gamma / (2 * beta) - 1) * a))
        for _ in range(iterations):
            u_new = scipy.linalg.lu_solve(lu, rhs0)
        a_new = (u_new - u) / (beta * h * h) - v / (beta * h) - (0.5 / beta - 1) * a
        v = v + h * ((1 - gamma) * a + gamma * a_new)
        u, a = u_new, a_new
        history[step] = u[-1]
    return history, {"peak_top_displacement_m": float(np.max(np.abs(history))),
                     "steps": float(n_steps)}


def oscillator_runner(scenario_path: Path, result_path: Path) -> None:
    """Case runner: :func:`oscillator_response` with its history written to the result."""
    history, metrics = oscillator_response(load_scenario(scenario_path))
    write_metrics_file(result_path, metrics, history)
