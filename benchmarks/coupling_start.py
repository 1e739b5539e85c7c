"""Where the start of a run enters the coupling-accuracy figures (docs/coupling-accuracy.md).

Two checks on the reduced paper case of ``benchmarks/coupling_accuracy.py`` (its record and
vehicles), printed as text:

1. **Explicit coupling's wheel-force error, early and late.** For macro steps 0.5–4 ms over
   0.2 s (three vehicles): the largest P and Q difference of explicit Gauss–Seidel from the
   monolithic solution at the same step, over each wheel's peak, with the instant it
   occurs, and the largest one after the first 0.05 s. In its first macro step an explicit
   vehicle sees the undeformed deck.
2. **The bridge's start at rest.** The monolithic solution's error against one at an eight
   times finer step (0.1 s, one vehicle), and its log–log slopes over 0.5–4 ms, for the
   bridge at rest with zero acceleration (as the bridge FMU starts) and for a consistent
   initial acceleration under the static wheel loads and the ground load
   (:meth:`bridge_fmu.model.BridgeModel.initial_state` with them).

Run: ``.venv/bin/python benchmarks/coupling_start.py`` (about 15 s).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from coupling_accuracy import STEPS_MS, ground_motion, scheme

from cosim.monolithic.comparison import (
    TrainHistory,
    cosimulate,
    relative_error,
    simulate_monolithic,
)
from cosim.monolithic.system import _loaded_points
from cosim.monolithic.train_setup import TrainOnBridge

OFFSET_S = 1.8
"""Record time at the window start [s] (the accuracy benchmark's default)."""


def explicit_early_and_late() -> None:
    ground, _ = ground_motion(OFFSET_S)
    case = TrainOnBridge(n_vehicles=3, s_front0=80.0, ground_acc=ground)
    print("explicit Gauss-Seidel against the monolithic solution at the same step")
    for h_ms in STEPS_MS:
        h = h_ms * 1e-3
        n = round(0.2 / h)
        mono = simulate_monolithic(case.monolithic(), h, n)
        explicit = cosimulate(case, scheme("explicit GS"), h, n)
        for name in ("wheel_p", "wheel_q"):
            a, b = getattr(explicit, name), getattr(mono, name)
            rel = np.abs(a - b) / np.max(np.abs(b), axis=0)
            k, wheel = np.unravel_index(int(np.argmax(rel)), rel.shape)
            later = rel[round(0.05 / h):].max()
            print(f"  H = {h_ms:g} ms, {name[-1].upper()}: largest {rel.max():.2e} at "
                  f"t = {mono.t[k]:.4f} s (wheel {wheel}); after 0.05 s {later:.2e}")


def _monolithic_history(case: TrainOnBridge, h: float, n: int, consistent: bool
                        ) -> TrainHistory:
    system = case.monolithic()
    state = system.initial_state()
    if consistent:
        wheels = system.contacts.at(0.0)
        loads = np.where(wheels.active[:, None], state.forces, 0.0)
        bridge = system.bridge.initial_state(_loaded_points(wheels.points), loads,
                                             np.asarray(case.ground_acc(0.0)))
        state = replace(state, bridge=bridge)
    mid = [system.bridge.midpoint_displacement(state.bridge)]
    p = [np.concatenate([v.wheel_forces(s).vertical_load
                         for v, s in zip(system.vehicles, state.vehicles, strict=True)])]
    q = [np.concatenate([v.wheel_forces(s).lateral_force
                         for v, s in zip(system.vehicles, state.vehicles, strict=True)])]
    for _ in range(n):
        state, out = system.step(state, h)
        mid.append(system.bridge.midpoint_displacement(state.bridge))
        p.append(np.concatenate([v.forces.vertical_load for v in out.vehicles]))
        q.append(np.concatenate([v.forces.lateral_force for v in out.vehicles]))
    mid = np.array(mid)
    return TrainHistory(np.arange(n + 1) * h, mid[:, 0], mid[:, 1], np.array(p), np.array(q),
                        np.zeros(n), 0)


def consistent_start() -> None:
    ground, _ = ground_motion(OFFSET_S)
    case = TrainOnBridge(n_vehicles=1, s_front0=80.0, ground_acc=ground)
    fine = STEPS_MS[0] * 1e-3 / 8
    print("monolithic solution against one at an eight times finer step (0.1 s): slopes")
    for consistent in (False, True):
        reference = _monolithic_history(case, fine, round(0.1 / fine), consistent)
        errors = []
        for h_ms in STEPS_MS:
            h = h_ms * 1e-3
            history = _monolithic_history(case, h, round(0.1 / h), consistent)
            errors.append(relative_error(history, reference.every(round(h / fine))))
        slopes = {key: float(np.polyfit(np.log(STEPS_MS), np.log([e[key] for e in errors]),
                                        1)[0]) for key in errors[0]}
        label = "consistent initial acceleration" if consistent else "bridge at rest"
        print(f"  {label}: " + ", ".join(f"{k} {v:.2f}" for k, v in slopes.items()))


if __name__ == "__main__":
    explicit_early_and_late()
    consistent_start()
