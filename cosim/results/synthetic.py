"""Analytic stand-in runs: run files whose signals are closed-form functions of time.

They exercise the results layer (metrics, summary, figures, report, compare) without a
simulation, with responses shaped like the paper's cases: a train of vehicles crossing a
207 m deck at 33.33 m/s, a quasi-static deflection under the train, and an enveloped
harmonic "earthquake" response. They are not simulation results; their record label says
so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.results import layout
from cosim.results.metadata import RunMetadata
from cosim.results.writer import RunWriter

WHEELSET_OFFSETS_M = (0.0, 2.5, 17.5, 20.0)
"""Distance of wheelsets 1..4 behind the front wheelset [m]."""


@dataclass(frozen=True)
class SyntheticRun:
    """Parameters of an analytic stand-in run.

    Attributes
    ----------
    case
        ``"train-only"`` (no earthquake), ``"ec8-mass"`` (no vehicles) or ``"coupled"``.
    n_vehicles
        Vehicles of the train (ignored for ``"ec8-mass"``).
    duration_s, step_s
        Length of the run and sample interval [s].
    earthquake_start_s
        Start of the enveloped excitation [s].
    bridge_length_m, speed_mps, spacing_m
        Deck length, running speed and distance between vehicle fronts.
    static_deflection_m
        Midpoint deflection under the train (vertical down, radial outwards) [m].
    seismic_amplitude_m
        Envelope peak of the seismic midpoint displacement (vertical, radial) [m].
    seismic_frequency_hz
        Frequency of the seismic midpoint response (vertical, radial) [Hz].
    pga_mps2
        Peak of the ground-acceleration envelope [m/s²].
    static_wheel_load_n
        Static vertical wheel load P_static [N].
    """

    case: str = "coupled"
    n_vehicles: int = 5
    duration_s: float = 14.0
    step_s: float = 0.005
    earthquake_start_s: float = 0.0
    bridge_length_m: float = 207.0
    speed_mps: float = 33.33
    spacing_m: float = 25.0
    static_deflection_m: tuple[float, float] = (0.004, 0.001)
    seismic_amplitude_m: tuple[float, float] = (0.002, 0.008)
    seismic_frequency_hz: tuple[float, float] = (3.2, 1.57)
    pga_mps2: float = 2.5
    static_wheel_load_n: float = 70e3

    @property
    def has_train(self) -> bool:
        return self.case != "ec8-mass"

    @property
    def has_earthquake(self) -> bool:
        return self.case != "train-only"


def _envelope(tau: np.ndarray, rise_s: float = 2.0) -> np.ndarray:
    """Saragoni–Hart-like envelope (τ/τp)·exp(1 − τ/τp), zero before τ = 0, peak 1 at τp."""
    tau = np.clip(tau, 0.0, None)
    return (tau / rise_s) * np.exp(1.0 - tau / rise_s)


def wheel_on_bridge(spec: SyntheticRun, time_s: np.ndarray, vehicle: int) -> np.ndarray:
    """On-bridge flags (n, 8) of the wheels of vehicle ``vehicle`` (1-based)."""
    offsets = np.repeat(WHEELSET_OFFSETS_M, 2) + (vehicle - 1) * spec.spacing_m
    position = spec.speed_mps * time_s[:, None] - offsets[None, :]
    return (position >= 0.0) & (position <= spec.bridge_length_m)


def write_synthetic_run(path: str | Path, spec: SyntheticRun | None = None) -> Path:
    """Write the analytic stand-in run ``spec`` to ``path`` and return the path."""
    spec = spec or SyntheticRun()
    n = round(spec.duration_s / spec.step_s) + 1
    t = np.arange(n) * spec.step_s
    tau = t - spec.earthquake_start_s
    env = _envelope(tau) if spec.has_earthquake else np.zeros(n)
    n_vehicles = spec.n_vehicles if spec.has_train else 0
    meta = RunMetadata(
        scenario_toml=(
            f'[scenario]\nname = "synthetic"\ncase = "{spec.case}"\n'
            f"[earthquake]\nstart_s = {spec.earthquake_start_s}\n"
        ),
        record_label="analytic stand-in (synthetic enveloped harmonic)",
        record_synthetic=True,
        solver="cosim",
        step_s=spec.step_s,
        case=spec.case,
        earthquake_start_s=spec.earthquake_start_s if spec.has_earthquake else None,
        name="synthetic",
    )
    values: dict[str, np.ndarray] = {}
    ground = [0.9, 1.0, 0.6]
    for key, share, f_hz in zip(layout.GROUND_COMPONENTS, ground, (2.3, 2.8, 5.8), strict=True):
        values[f"ground/{key}"] = share * spec.pga_mps2 * env * np.sin(2 * np.pi * f_hz * tau)
    on_any = np.zeros(n)
    for m in range(1, n_vehicles + 1):
        on = wheel_on_bridge(spec, t, m)
        on_any += on.mean(axis=1)
        g = layout.vehicle_group(m)
        phase = 0.7 * m
        base = 0.2 * np.sin(2 * np.pi * 1.1 * t + phase)
        quake = env[:, None] * np.sin(2 * np.pi * np.array([2.9, 3.1, 3.3]) * tau[:, None])
        values[f"{g}/carbody_az"] = base[:, None] + 1.2 * quake
        values[f"{g}/carbody_ay"] = 0.5 * base[:, None] + 0.9 * quake
        wheel_phase = np.arange(8) * np.pi / 4
        wave = np.sin(2 * np.pi * 2.2 * tau[:, None] + wheel_phase)
        P = spec.static_wheel_load_n * (1.0 - 0.5 * env[:, None] * wave)
        Q = spec.static_wheel_load_n * (0.05 + 0.3 * env[:, None] * np.cos(2.0 * wave))
        values[f"{g}/P"], values[f"{g}/Q"] = P, Q
        values[f"{g}/on_bridge"], values[f"{g}/contact"] = on, P > 0
        # wheelsets 30 mm off the rail centre, moved by up to 12 mm by the earthquake
        values[f"{g}/wheelset_dy"] = -0.03 + 0.012 * env[:, None] * np.sin(
            2 * np.pi * 1.6 * tau[:, None] + np.arange(4) * np.pi / 3)
    load_shape = np.clip(on_any / 2.0, 0.0, 1.0)  # deflection grows with the vehicles on
    for i, key in enumerate(("bridge/midpoint_uz", "bridge/midpoint_ur")):
        sign = -1.0 if i == 0 else 1.0
        seismic = (
            spec.seismic_amplitude_m[i]
            * env
            * np.sin(2 * np.pi * spec.seismic_frequency_hz[i] * tau)
        )
        values[key] = sign * spec.static_deflection_m[i] * load_shape + seismic
    values["coupling/iterations"] = 2 + (np.arange(n) % 3)
    values["coupling/residual"] = np.full(n, 1e-7)
    values["coupling/iterations"][0] = 0  # the initial sample ends no macro step
    values["coupling/residual"][0] = 0.0
    with RunWriter(path, meta) as writer:
        writer.define_all(layout.standard_signals(n_vehicles, coupling=True))
        for m in range(1, n_vehicles + 1):
            writer.define_constant(
                f"{layout.vehicle_group(m)}/P_static",
                np.full(8, spec.static_wheel_load_n),
                "N",
                "static vertical wheel load of wheels 1..8 (quasi-static equilibrium)",
            )
        writer.append_block(t, values)
    return Path(path)
