"""The ways results leave the physics, timed against the ways they left before, interleaved.

The machine's speed scatters by a quarter and more between whole runs, and drifts within a
run: more than the changes measured here. Each case therefore runs two copies of the same
work side by side, one through the current code and one the earlier way, and alternates
between them step by step (which goes first alternates too), so that both see the same
machine; it prints the CPU time of each per step and the ratio current / earlier (below
1: the current code is faster), and checks that both copies give the same results bit for
bit. The earlier ways are reproduced from code that is still in place:

- ``vehicle-slave``: ten vehicle FMU slaves (in-process, the paper vehicle on the curved
  bridge, its front wheels entering it) through ``--steps`` macro steps of three coupling
  iterations with restores, as the co-simulation steps them: the step into the slave's
  buffers (``VehicleModel.step_into``) against the step through ``RailKinematics``,
  ``VehicleModel.step``, ``WheelForces`` and the slave's ``_publish``;
- ``monolithic-outputs``: the monolithic solver on the paper case (ten vehicles, the
  earthquake) from ``--start`` s on: the per-vehicle outputs of a step built when read
  against built every step (``MonolithicOutputs.vehicles`` read after each step);
- ``run-file``: a run file of 90 signals of 8 columns flushed every 200 rows, the datasets
  opened once per handle of the file against looked up by name at every flush.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/output_paths.py``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import paper_case  # the paper case's plan

CASES = ("vehicle-slave", "monolithic-outputs", "run-file")
H = 5e-3


def _interleaved(current: Callable[[int], object], earlier: Callable[[int], object],
                 steps: int, values: Callable[[object], np.ndarray] = np.asarray
                 ) -> tuple[float, float]:
    """CPU time [s] per call of ``current(n)`` and ``earlier(n)``, called in turn for n = 0 ..
    steps − 1 (which goes first alternating); ``values`` of their results (taken outside
    the timing) must be equal bit for bit."""
    spent = {"current": 0.0, "earlier": 0.0}
    for n in range(steps):
        order = (("current", current), ("earlier", earlier))
        results = {}
        for name, work in order if n % 2 == 0 else order[::-1]:
            begin = time.process_time()
            results[name] = work(n)
            spent[name] += time.process_time() - begin
        a, b = (np.ascontiguousarray(values(results[k])) for k in ("current", "earlier"))
        if a.dtype != b.dtype or a.shape != b.shape or a.tobytes() != b.tobytes():
            raise AssertionError(f"step {n}: the two ways give different results")
    return spent["current"] / steps, spent["earlier"] / steps


def _vehicle_slaves(steps: int) -> tuple[float, float]:
    from vehicle_fmu.cosim_vehicle_slave import CosimVehicle
    from vehicle_fmu.slave_state import check_step_start

    probe = CosimVehicle(instance_name="p")
    probe.exit_initialization_mode()
    first = float(probe._model.wheel_offsets[0])

    def fleet() -> list[CosimVehicle]:
        slaves = []
        for m in range(10):
            slave = CosimVehicle(instance_name=f"v{m}")
            # the vehicles 25 m apart, the first one's front wheels entering the bridge
            slave.s_front0, slave.position_in_train = first - 0.3, m + 1
            slave.friction, slave.warm_steps = 0.4, True
            slave.exit_initialization_mode()
            slaves.append(slave)
        return slaves

    def earlier_advance(self, current_time: float, step_size: float) -> None:
        check_step_start(current_time, self._state.t)
        instant = self._instant_at(current_time + step_size)
        rail = instant.rail_kinematics(self._rail)
        self._state, wheel = self._model.step(self._state, step_size, rail,
                                              self._ground.copy(), warm=self.warm_steps)
        self._publish(instant, wheel, rail)

    def macro(slaves: list[CosimVehicle], n: int, advance) -> np.ndarray:
        for m, slave in enumerate(slaves):
            saved = slave._get_fmu_state()
            for iteration in range(3):
                if iteration:
                    slave._set_fmu_state(saved)
                phase = 0.5 * n + 0.3 * m + 1e-4 * iteration
                slave._rail[...] = 1e-4 * np.sin(np.arange(64) + phase).reshape(8, 8)
                slave._ground[:] = [0.3 * np.sin(phase), 0.2, -0.1]
                advance(slave, n * H, H)
        return np.concatenate([slave._buffers for slave in slaves])

    current, earlier = fleet(), fleet()
    current_advance = CosimVehicle._advance
    per_macro = _interleaved(lambda n: macro(current, n, current_advance),
                             lambda n: macro(earlier, n, earlier_advance), steps)
    return per_macro[0] / 30, per_macro[1] / 30  # a vehicle step: 10 vehicles, 3 iterations


def _monolithic(steps: int, start: float) -> tuple[float, float]:
    from cosim.study.ground import run_ground_motion
    from cosim.study.monolithic_backend import monolithic_system

    plan = paper_case._plan(10, None, "monolithic")
    motion = run_ground_motion(plan, paper_case.SCENARIO.parent)
    systems = [monolithic_system(plan, motion) for _ in range(2)]
    states = [system.initial_state() for system in systems]
    for _ in range(round(start / plan.step_s)):  # to where the train is on the bridge
        states = [system.step(state, plan.step_s)[0]
                  for system, state in zip(systems, states, strict=True)]

    def stepped(k: int, read: bool) -> Callable[[int], object]:
        def work(n: int) -> object:
            states[k], outputs = systems[k].step(states[k], plan.step_s)
            if read:
                outputs.vehicles  # noqa: B018  (built: the earlier cost)
            return outputs
        return work

    def vehicle_outputs(outputs) -> np.ndarray:
        """Every vehicle's outputs (forces, indices, rail motion, points) as one array."""
        return np.concatenate([np.concatenate([
            v.forces.force.ravel(), v.forces.vertical_load, v.forces.lateral_force,
            v.forces.floor_acceleration.ravel(), v.rail.u.ravel(), v.rail.v.ravel(),
            v.rail.a.ravel(), v.rail.vx, v.rail.yaw, v.points.s]) for v in outputs.vehicles])

    return _interleaved(stepped(0, False), stepped(1, True), steps, vehicle_outputs)


def _run_file(flushes: int) -> tuple[float, float]:
    from cosim.results import layout
    from cosim.results.metadata import RunMetadata
    from cosim.results.writer import RunWriter

    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=H)
    keys = [f"group_{k // 10}/signal_{k}" for k in range(90)]
    rows = 200
    with tempfile.TemporaryDirectory() as tmp:
        writers = [RunWriter(Path(tmp) / f"run{k}.h5", meta, flush_interval_s=1e9)
                   for k in range(2)]
        for writer in writers:
            for key in keys:
                writer.define(key, "m", "a signal", columns=8)

        def flushed(k: int) -> Callable[[int], float]:
            def work(n: int) -> float:
                writer = writers[k]
                times = (np.arange(rows) + n * rows) * H
                writer.append_block(times, {key: np.full((rows, 8), float(n)) for key in keys})
                if k:
                    writer._datasets = {}  # the earlier way: looked up at every flush
                writer.flush()
                return float(writer.rows)
            return work

        result = _interleaved(flushed(0), flushed(1), flushes)
        for writer in writers:
            writer.close(metrics={})
        files = [h5py.File(Path(tmp) / f"run{k}.h5", "r") for k in range(2)]
        for key in (*keys, None):  # what each wrote: the signals, then the time
            name = layout.TIME_DATASET if key is None else f"{layout.SIGNALS_GROUP}/{key}"
            a, b = (f[name][()] for f in files)
            if a.dtype != b.dtype or a.shape != b.shape or a.tobytes() != b.tobytes():
                raise AssertionError(f"the run files differ in {name}")
        for f in files:
            f.close()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200,
                        help="macro steps of the slaves and of the monolithic solver")
    parser.add_argument("--start", type=float, default=3.0,
                        help="monolithic: simulated time stepped before the timed steps [s]")
    parser.add_argument("--flushes", type=int, default=40, help="run-file flushes")
    parser.add_argument("--case", choices=CASES, action="append",
                        help="cases to run (default: all)")
    args = parser.parse_args()
    for case in args.case or CASES:
        if case == "vehicle-slave":
            current, earlier = _vehicle_slaves(args.steps)
            what = f"a vehicle FMU step ({args.steps} macro steps of ten vehicles)"
        elif case == "monolithic-outputs":
            current, earlier = _monolithic(args.steps, args.start)
            what = f"a monolithic step ({args.steps} steps from {args.start:g} s)"
        else:
            current, earlier = _run_file(args.flushes)
            what = f"a flush of 90 signals ({args.flushes} flushes)"
        print(f"{case}: CPU time of {what}: current {current * 1e6:.1f} µs, earlier "
              f"{earlier * 1e6:.1f} µs, ratio {current / earlier:.3f}; results equal bit "
              "for bit", flush=True)


if __name__ == "__main__":
    main()
