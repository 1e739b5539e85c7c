"""Eleven FMUs (the paper bridge and a train of ten vehicles) in one process give results
identical to the same FMUs each in its own process."""

from __future__ import annotations

import numpy as np
from fmu_support import ProcessFMU, TrainCoupling, bridge_fmu, vehicle_fmu

from cosim.interface.connected_fmu import InterfaceFMU

VEHICLES = 10
H, STEPS = 5e-3, 6


def _vehicle_parameters(m: int) -> dict:
    """Vehicle m + 1 of a train whose front is 150 m onto the curved bridge (track 1,
    2.25 m left of the deck axis, R = 750 m, cant 0.105 rad): 6 vehicles on the deck, the
    others behind it on the embankment."""
    return {"s_front0": 150.0, "position_in_train": m + 1, "vehicle_spacing": 25.0,
            "track": 1, "track_offset": 2.25, "radius": 750.0, "cant": 0.105,
            "approach_length": 100.0, "bridge_length": 207.0, "line_length": 600.0}


def _ground(n: int) -> tuple[float, float, float]:
    """A short made-up ground acceleration [m/s²] so every ground input is exercised."""
    return (0.8 * np.sin(3.0 * n), -0.5 * np.cos(2.0 * n), 0.2 * np.sin(n))


def _run(factory) -> list[np.ndarray]:
    bridge = factory(bridge_fmu(8 * VEHICLES), "bridge", "bridge", parameters={})
    vehicles = [factory(vehicle_fmu(), "vehicle", f"vehicle{m + 1}",
                        parameters=_vehicle_parameters(m)) for m in range(VEHICLES)]
    coupling = TrainCoupling(vehicles, bridge, rel_tol=0.0, max_iterations=2)
    history = []
    try:
        for n in range(STEPS):
            coupling.step(n * H, H, _ground(n + 1))
            monitors = bridge.get(["deck_mid.uz", "deck_mid.ur", "deck_mid.az", "deck_mid.ar"])
            values = [*coupling.wheels.values(), *coupling.rail.values(), *monitors.values()]
            on_bridge = sum(bool(v) for k, v in coupling.wheels.items() if "on_bridge" in k)
            history.append(np.array(values, dtype=float))
            assert on_bridge == 48, on_bridge
    finally:
        for fmu in [bridge, *vehicles]:
            fmu.close()
    return history


def test_eleven_fmus_in_one_process_equal_separate_processes():
    """Two Gauss–Seidel iterations with rollback per step, 6 steps under ground motion: every
    wheel output, rail motion and deck monitor is bitwise the same whether the eleven FMUs
    share this process (the ten vehicles share one slave module) or each runs in its own.
    Sanity: exactly the 48 wheels of vehicles 1–6 are on the deck at every step (fronts at
    150, 125, ..., 25 m, wheelsets 2.25–22.75 m behind), and the suddenly applied train
    weight has moved the deck midpoint down after 30 ms."""
    together = _run(InterfaceFMU)
    apart = _run(ProcessFMU)
    assert len(together) == len(apart) == STEPS
    for a, b in zip(together, apart, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.all(np.isfinite(together[-1]))
    assert together[-1][-4] < together[0][-4] < 0.0  # deck_mid.uz
