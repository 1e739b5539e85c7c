"""The study's per-instant observers, made cheaper, against what they did before.

``ContactLossObserver`` gathers the wheels' ``Fz`` from the output buffer and tells its
monitor P = −Fz with the on-bridge flags as the master keeps them (C ints); the monitor
returns early on a sample with no new loss. The events, their order (P with its sign of
zero), the records and the ``stop`` error must be exactly those of a monitor told every
sample from the per-vehicle arrays.
``CosimRecorder`` gathers each instant into a reused block; the blocks it hands over must hold
exactly the outputs at each instant.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cosim.master.variables import VariableType
from cosim.study.contact_loss import ContactLossError, ContactLossMonitor, ContactLossObserver
from cosim.study.cosim_backend import CosimRecorder
from cosim.study.ground import GROUND_OUTPUTS

VEHICLES = ["vehicle_01", "vehicle_02"]
WHEELS = 8


def fake_system(extra_real: list[str] = ()) -> SimpleNamespace:
    """Output names and buffers of a co-simulation with two vehicles (the layout the
    observers read); Booleans as C ints, as the master keeps them."""
    real = list(extra_real) + [f"{v}.wheel[{k}].F{c}" for v in VEHICLES
                               for k in range(1, WHEELS + 1) for c in "xyz"]
    boolean = [f"{v}.wheel[{k}].on_bridge" for v in VEHICLES for k in range(1, WHEELS + 1)]
    names = {VariableType.REAL: real, VariableType.BOOLEAN: boolean}
    outputs = {VariableType.REAL: np.zeros(len(real)),
               VariableType.BOOLEAN: np.zeros(len(boolean), dtype=np.int32)}
    return SimpleNamespace(output_names=names, outputs=outputs)


def fz_samples() -> list[np.ndarray]:
    """Wheel ``Fz`` [N] (2, 8) per sample: loaded wheels, then exactly 0.0 and −0.0 (both
    lost), NaN (not lost), two wheels at once, regained contact, repeated identical sets."""
    base = np.full((2, WHEELS), -7e4)
    samples = [base.copy() for _ in range(12)]
    samples[2][0, 3] = 0.0
    samples[3][0, 3] = 0.0
    samples[4][1, 0] = -0.0
    samples[5][1, 1] = np.nan
    samples[6][0, 0] = 1e3
    samples[6][1, 7] = 5.0
    samples[7][0, 0] = 2e3
    samples[7][1, 7] = 6.0
    samples[9][0, 0] = 1e3
    samples[10][0, 0] = 1e3
    return samples


def run_both(policy: str):
    """The observer and a monitor told every sample, over :func:`fz_samples`; returns the
    two monitors, their records and the sample at which each raised (``None`` if none)."""
    system = fake_system()
    real, boolean = system.outputs[VariableType.REAL], system.outputs[VariableType.BOOLEAN]
    fz = np.arange(len(real)).reshape(2, WHEELS, 3)[..., 2]
    records = ([], [])
    watched = ContactLossMonitor(policy, 2, 0.25, records[0].append)
    direct = ContactLossMonitor(policy, 2, 0.25, records[1].append)
    observer = ContactLossObserver(watched, VEHICLES)
    observer.started(system, 0.0, 0.01, len(fz_samples()))
    raised = [None, None]
    for step, sample in enumerate(fz_samples()):
        real[fz] = sample
        boolean[:] = (np.arange(16) + step) % 3 != 0
        time = 0.01 * step
        calls = ((observer.recorded, (step, time, system, None)),
                 (direct.check, (time, [-sample[0], -sample[1]],
                                 [boolean[:8].astype(bool), boolean[8:].astype(bool)])))
        for j, (call, args) in enumerate(calls):
            if raised[j] is None:
                try:
                    call(*args)
                except ContactLossError as exc:
                    raised[j] = (step, [e.describe() for e in exc.events])
    return watched, direct, records, raised


def test_contact_loss_events_are_those_of_a_monitor_told_every_sample() -> None:
    """Policy ``warn``: the same events (vehicle, wheel, both clocks, P with its sign of
    zero, on-bridge flag) in the same order, the same records, the same final state."""
    watched, direct, records, raised = run_both("warn")
    # the samples are built to give five events: (1, 4), (2, 1), (1, 1) with (2, 8), (1, 1)
    assert [(e.vehicle, e.wheel) for e in direct.events] == [(1, 4), (2, 1), (1, 1), (2, 8),
                                                             (1, 1)]
    assert watched.events == direct.events
    assert records[0] == records[1]
    assert [np.signbit(e.load_n) for e in watched.events] == [
        np.signbit(e.load_n) for e in direct.events]
    assert np.array_equal(watched._lost, direct._lost)
    assert raised == [None, None]


def test_contact_loss_stop_raises_at_the_same_sample() -> None:
    """Policy ``stop``: both raise at the first loss, naming the same wheel."""
    _, _, _, raised = run_both("stop")
    assert raised[0] is not None and raised[0] == raised[1]
    assert raised[0][0] == 2


class BlockSink:
    """Keeps every block handed over (copies of what arrives)."""

    def __init__(self) -> None:
        self.blocks = []
        self.static = None

    def declare_static_loads(self, loads) -> None:
        self.static = [np.array(p) for p in loads]

    def flush_due(self) -> bool:
        return False

    def append_block(self, times, midpoint, ground, vehicles, iterations, residual) -> None:
        self.blocks.append((times, midpoint, ground, vehicles, iterations, residual))


def test_recorder_blocks_hold_the_outputs_of_every_instant() -> None:
    """300 instants (more than one block of 256, so the block buffers are reused): every
    recorded value equals the output it names at that instant, bitwise."""
    extra = ["bridge.deck_mid.uz", "bridge.deck_mid.ur", *[f"ground.{q}" for q in GROUND_OUTPUTS],
             *[f"{v}.floor.{q}" for v in VEHICLES for q in ("az", "ay")]]
    system = fake_system(extra)
    names = system.output_names[VariableType.REAL]
    real, boolean = system.outputs[VariableType.REAL], system.outputs[VariableType.BOOLEAN]
    index = {n: k for k, n in enumerate(names)}
    sink = BlockSink()
    recorder = CosimRecorder(sink, 2, time_offset_s=1.5)
    rng = np.random.default_rng(5)
    real[:] = rng.standard_normal(len(real))
    recorder.started(system, 0.0, 0.005, 299)
    history = []
    for step in range(300):
        real[:] = rng.standard_normal(len(real))
        boolean[:] = rng.random(len(boolean)) < 0.5
        diagnostics = None if step == 0 else SimpleNamespace(iterations=step % 4 + 1,
                                                             residuals=[1e-7 * step, 2e-9])
        recorder.recorded(step, 0.005 * step, system, diagnostics)
        history.append((real.copy(), boolean.copy()))
    recorder.finished(None)
    assert [len(b[0]) for b in sink.blocks] == [256, 44]
    times = np.concatenate([b[0] for b in sink.blocks])
    assert np.array_equal(times, 0.005 * np.arange(300) - 1.5)
    midpoint = np.concatenate([b[1] for b in sink.blocks])
    ground = np.concatenate([b[2] for b in sink.blocks])
    iterations = np.concatenate([b[4] for b in sink.blocks])
    residual = np.concatenate([b[5] for b in sink.blocks])
    for step, (values, flags) in enumerate(history):
        block, row = sink.blocks[step // 256], step % 256
        assert np.array_equal(midpoint[step], values[[index["bridge.deck_mid.uz"],
                                                      index["bridge.deck_mid.ur"]]])
        assert np.array_equal(ground[step], values[[index[f"ground.{q}"]
                                                    for q in GROUND_OUTPUTS]])
        assert iterations[step] == (0 if step == 0 else step % 4 + 1)
        assert residual[step] == (0.0 if step == 0 else max(1e-7 * step, 2e-9))
        for m, v in enumerate(VEHICLES):
            sample = block[3][m]
            force = [[values[index[f"{v}.wheel[{k}].F{c}"]] for c in "xyz"]
                     for k in range(1, WHEELS + 1)]
            assert np.array_equal(sample.force[row], force)
            assert sample.carbody_az[row][1] == values[index[f"{v}.floor.az"]]
            assert sample.carbody_ay[row][1] == values[index[f"{v}.floor.ay"]]
            assert np.isnan(sample.carbody_az[row][[0, 2]]).all()
            assert np.array_equal(sample.on_bridge[row], flags[8 * m: 8 * m + 8] != 0)
            assert np.array_equal(sample.contact[row], -np.array(force)[:, 2] > 0.0)


@pytest.mark.parametrize("value", [0.0, -0.0])
def test_contact_loss_at_exactly_zero_load(value: float) -> None:
    """``Fz`` exactly ±0 is a loss (P = −Fz ≤ 0), as the monitor defines it."""
    system = fake_system()
    real = system.outputs[VariableType.REAL]
    fz = np.arange(len(real)).reshape(2, WHEELS, 3)[..., 2]
    real[fz] = -7e4
    monitor = ContactLossMonitor("warn", 2, 0.0)
    observer = ContactLossObserver(monitor, VEHICLES)
    observer.started(system, 0.0, 0.01, 2)
    observer.recorded(0, 0.0, system, None)
    real[fz[1, 4]] = value
    observer.recorded(1, 0.01, system, None)
    assert [(e.vehicle, e.wheel) for e in monitor.events] == [(2, 5)]
