"""Histories of the compared signals, from a monolithic run and from a co-simulation.

The signals are those the coupling-accuracy evidence is stated in: the deck-midpoint
vertical and radial displacement and every wheel's vertical load P and lateral force Q. From
a co-simulation they are read from the interface outputs (``deck_mid.uz``, ``deck_mid.ur``;
P = −F_z, Q = sign(y)·F_y with F the wheel's force on the rail in T and y ≈ ±b the contact
point's lateral position, so that Q is positive pushing the rail outwards, towards its field
side, as :func:`vehicle_fmu.outputs.wheel_outputs` defines it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.schemes import Scheme, make_scheme
from cosim.monolithic.system import MonolithicSystem
from cosim.monolithic.train_setup import TrainOnBridge

__all__ = ["TrainHistory", "cosimulate", "coupling_measures", "implicit_gauss_seidel",
           "relative_error", "simulate_monolithic"]


def coupling_measures(tolerance: float) -> list[ConvergenceMeasure]:
    """Absolute convergence measures of the train–bridge interface at ``tolerance``, each
    coupled quantity on its own scale: bridge inputs (forces) 100 kN, rail displacement
    1 mm, rail velocity (also along the track) 0.1 m/s, rail acceleration 10 m/s², rail yaw
    1e-4 rad."""
    return [ConvergenceMeasure("absolute", tolerance, "bridge.*", 1e5),
            ConvergenceMeasure("absolute", tolerance, "veh*u[yz]", 1e-3),
            ConvergenceMeasure("absolute", tolerance, "veh*v[xyz]", 1e-1),
            ConvergenceMeasure("absolute", tolerance, "veh*a[yz]", 10.0),
            ConvergenceMeasure("absolute", tolerance, "veh*yaw", 1e-4)]


def implicit_gauss_seidel(tolerance: float = 1e-10, acceleration: str = "none",
                          max_iterations: int = 50) -> Scheme:
    """Implicit Gauss–Seidel (vehicles, then bridge) converged to ``tolerance`` of
    :func:`coupling_measures`; plain iteration by default (the condensed coupling contracts
    by about 0.02 per iteration at millisecond steps)."""
    return make_scheme("gauss-seidel", True, acceleration=make_acceleration(acceleration),
                       max_iterations=max_iterations, measures=coupling_measures(tolerance))


@dataclass(frozen=True)
class TrainHistory:
    """Signals on the time grid t_k = k·h, k = 0..n.

    Attributes
    ----------
    t
        Times [s], shape (n + 1,).
    mid_vertical, mid_radial
        Deck-midpoint vertical (up) and radial (outward) displacement [m], shape (n + 1,).
    wheel_p, wheel_q
        P and Q of every wheel [N], shape (n + 1, n_wheels), vehicles in order.
    iterations
        Iterations per step, shape (n,).
    wall_seconds
        Wall time of the run [s].
    """

    t: NDArray
    mid_vertical: NDArray
    mid_radial: NDArray
    wheel_p: NDArray
    wheel_q: NDArray
    iterations: NDArray
    wall_seconds: float

    def every(self, stride: int) -> TrainHistory:
        """The history at every ``stride``-th time (a coarser grid's instants)."""
        s = slice(None, None, stride)
        return TrainHistory(self.t[s], self.mid_vertical[s], self.mid_radial[s],
                            self.wheel_p[s], self.wheel_q[s], self.iterations,
                            self.wall_seconds)


def relative_error(result: TrainHistory, reference: TrainHistory) -> dict[str, float]:
    """Largest difference of each signal over the peak of its reference, on common times.

    Returns ``mid_vertical``, ``mid_radial`` (max |Δ| / max |ref|), and ``wheel_p``,
    ``wheel_q``: the largest over the wheels of each wheel's max |Δ| / max |ref|.
    """
    if not np.allclose(result.t, reference.t, rtol=0, atol=1e-9):
        raise ValueError("histories are not on the same time grid")
    out = {}
    for name in ("mid_vertical", "mid_radial", "wheel_p", "wheel_q"):
        a, b = getattr(result, name), getattr(reference, name)
        out[name] = float(np.max(np.max(np.abs(a - b), axis=0) / np.max(np.abs(b), axis=0)))
    return out


def simulate_monolithic(system: MonolithicSystem, h: float, n_steps: int) -> TrainHistory:
    """Run ``system`` from its initial state over ``n_steps`` steps of ``h`` [s]."""
    started = time.perf_counter()
    state = system.initial_state()
    initial = [v.wheel_forces(s) for v, s in zip(system.vehicles, state.vehicles, strict=True)]
    p = [np.concatenate([w.vertical_load for w in initial])]
    q = [np.concatenate([w.lateral_force for w in initial])]
    mid = [system.bridge.midpoint_displacement(state.bridge)]
    iterations = []
    for _ in range(n_steps):
        state, out = system.step(state, h)
        p.append(np.concatenate([v.forces.vertical_load for v in out.vehicles]))
        q.append(np.concatenate([v.forces.lateral_force for v in out.vehicles]))
        mid.append(system.bridge.midpoint_displacement(state.bridge))
        iterations.append(out.iterations)
    mid = np.array(mid)
    return TrainHistory(np.arange(n_steps + 1) * h, mid[:, 0], mid[:, 1], np.array(p),
                        np.array(q), np.array(iterations),
                        time.perf_counter() - started)


def cosimulate(case: TrainOnBridge, scheme: Scheme, h: float, n_steps: int,
               system: CoupledSystem | None = None) -> TrainHistory:
    """Co-simulate ``case`` with ``scheme`` over ``n_steps`` macro steps of ``h`` [s]
    (``system``: its coupled system, by default :meth:`TrainOnBridge.coupled_system`)."""
    started = time.perf_counter()
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    system = case.coupled_system() if system is None else system
    Execution(system, scheme, [recorder, diagnostics]).run(n_steps * h, h)
    p, q = [], []
    for m in range(1, case.n_vehicles + 1):
        for k in range(1, 9):
            wheel = f"veh{m}.wheel[{k}]"
            p.append(-recorder.values(f"{wheel}.Fz"))
            q.append(np.sign(recorder.values(f"{wheel}.y")) * recorder.values(f"{wheel}.Fy"))
    return TrainHistory(recorder.time, recorder.values("bridge.deck_mid.uz"),
                        recorder.values("bridge.deck_mid.ur"), np.column_stack(p),
                        np.column_stack(q), np.asarray(diagnostics.iterations),
                        time.perf_counter() - started)
