"""Repeated vehicle steps from scratch against warm ones, interleaved in one run.

A coupled solve steps each vehicle several times from the same start state under rail
motions a coupling correction apart. This benchmark takes the paper's vehicle on the paper
bridge's curve through ``--steps`` steps of 5 ms under a travelling rail wave, and at each
step repeats the step ``--repeats`` times under slightly shifted rails: once with every
repeat from scratch, once with every repeat warm (``VehicleModel.step(..., warm=True)``),
the two in turn, ``--rounds`` times. The same for ten such vehicles stepped together by
``VehicleBatch.step`` (the monolithic solver's call). It prints the CPU time per repeated
vehicle step (best round), the ratio warm / from scratch, the largest difference of the
wheel forces between the two and, for the batch, the Newton iterations a step.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/warm_steps.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.batch import VehicleBatch
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

H = 5e-3
FLEET = 10


def _rails(t: float, n_wheels: int, shift: float) -> np.ndarray:
    """Rail motion (n_wheels, 8) of a wave reaching the wheels one by one, ``shift`` [s]
    moving it as a coupling correction would."""
    k = np.arange(n_wheels)
    phase = np.maximum(t - 0.01 * k, 0.0) + shift
    return np.column_stack([
        2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase),
        8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase),
        -3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase),
        1e-4 * np.sin(20 * phase), 3e-6 * np.cos(25 * phase)])


def _fleet() -> list[VehicleModel]:
    bridge = BridgeParameters.paper()
    line = Alignment.circular(bridge.radius, 3000.0, cant=bridge.cant).track(0.0)
    params = VehicleParameters.load("pioneer")
    return [VehicleModel(params, line, 120 / 3.6, 400.0 - 25.0 * m) for m in range(FLEET)]


def single(model: VehicleModel, steps: int, repeats: int, warm: bool
           ) -> tuple[float, None, list[np.ndarray]]:
    """CPU time [s] of the repeated steps, None (their iterations are not outputs) and
    their wheel forces."""
    acc = np.array([0.8, 0.6, 0.3])
    state = model.equilibrium_state()
    timed, forces = 0.0, []
    for _ in range(steps):
        t = state.t + H
        first, _ = model.step(state, H, RailKinematics.of_packed(_rails(t, 8, 0.0)), acc)
        for r in range(1, repeats + 1):
            rail = RailKinematics.of_packed(_rails(t, 8, 2e-4 * r))
            begin = time.process_time()
            _, wheel = model.step(state, H, rail, acc, warm=warm)
            timed += time.process_time() - begin
            forces.append(wheel.force)
        state = first
    return timed, None, forces


def batched(models: list[VehicleModel], steps: int, repeats: int, warm: bool
            ) -> tuple[float, list[int], list[np.ndarray]]:
    """As :func:`single` for the fleet in one :class:`VehicleBatch` (every vehicle
    repeated)."""
    batch = VehicleBatch.of(models)
    acc = np.array([0.8, 0.6, 0.3])
    states = tuple(m.equilibrium_state() for m in models)
    every = np.ones(len(models), dtype=bool)
    timed, iterations, forces = 0.0, [], []
    for _ in range(steps):
        t = states[0].t + H
        first = last = batch.step(states, H, _rails(t, 8 * len(models), 0.0), acc)
        ends = tuple(first.state(m) for m in range(len(models)))
        for r in range(1, repeats + 1):
            rails = _rails(t, 8 * len(models), 2e-4 * r)
            begin = time.process_time()
            last = batch.step(states, H, rails, acc, every, last, warm=warm)
            timed += time.process_time() - begin
            iterations.extend(last.arrays.iterations.tolist())
            forces.append(last.forces.copy())
        states = ends
    return timed, iterations, forces


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    fleet = _fleet()
    cases = {"VehicleModel.step": lambda warm: single(fleet[0], args.steps, args.repeats, warm),
             "VehicleBatch.step (10 vehicles)": lambda warm: batched(
                 fleet, args.steps, args.repeats, warm)}
    for name, run in cases.items():
        run(False), run(True)  # compiled code loaded, caches filled
        best = {False: np.inf, True: np.inf}
        results = {}
        for _ in range(args.rounds):
            for warm in (False, True):
                timed, iterations, forces = run(warm)
                best[warm] = min(best[warm], timed)
                results[warm] = (iterations, forces)
        per_step = args.steps * args.repeats * (FLEET if "Batch" in name else 1)
        cold_us, warm_us = (1e6 * best[w] / per_step for w in (False, True))
        difference = max(float(np.max(np.abs(a - b)))
                         for a, b in zip(results[False][1], results[True][1], strict=True))
        print(f"{name}: {cold_us:.1f} µs a repeated vehicle step from scratch, "
              f"{warm_us:.1f} warm, warm / from scratch {warm_us / cold_us:.3f}; largest "
              f"wheel-force difference {difference:.2e} N")
        if results[False][0] is not None:
            for warm in (False, True):
                its = np.array(results[warm][0])
                print(f"  Newton iterations a step ({'warm' if warm else 'from scratch'}): "
                      f"{its.mean():.2f}")


if __name__ == "__main__":
    main()
