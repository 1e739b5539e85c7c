"""The ways results leave the physics, timed against the ways they left before, in one run.

The machine's speed scatters by a quarter between whole benchmark runs, more than the
changes measured here. Each case therefore runs the paper case (``examples/paper.toml``,
case iii, ten vehicles, the first ``--duration`` seconds) several times in one process,
the current code and the earlier way of the same work in turn, and prints the CPU time of
each run, the ratio current / earlier of each pair (below 1: the current code is faster;
which of the two goes first alternates) and that of the best runs. The earlier ways are
reproduced from code that is still in place:

- ``vehicle-slave``: the vehicle FMU's step into its buffers
  (``VehicleModel.step_into``) against the step through ``RailKinematics``,
  ``VehicleModel.step``, ``WheelForces`` and the slave's ``_publish`` (co-simulation);
- ``monolithic-outputs``: the per-vehicle outputs of a monolithic step built only when read
  against built every step (``MonolithicOutputs.vehicles`` read after each step);
- ``run-file``: the run file's datasets opened once per flush handle against looked up by
  name at every flush (co-simulation).

The results are the same bit for bit either way (tests). Run:
``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/output_paths.py``.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import paper_case  # the paper case's plan and the libraries a run imports

CASES = ("vehicle-slave", "monolithic-outputs", "run-file")


def _runner(solver: str, duration: float) -> Callable[[], float]:
    """A function that runs the first ``duration`` s of the paper case with ``solver`` and
    returns its CPU time [s]."""
    from cosim.study.run import run_plan

    plan = paper_case._plan(10, duration, solver)

    def run() -> float:
        with tempfile.TemporaryDirectory() as tmp:
            begin = time.process_time()
            run_plan(plan, Path(tmp) / "run.h5", solver=solver,
                     base_dir=paper_case.SCENARIO.parent)
            return time.process_time() - begin

    return run


@contextmanager
def _earlier_vehicle_slave() -> Iterator[None]:
    """The vehicle FMU slave stepping as it did before ``step_into``."""
    slave = sys.modules["cosim_vehicle_slave"]  # the FMU's module, imported by the first run
    current = slave.CosimVehicle._advance

    def advance(self, current_time: float, step_size: float) -> None:
        slave.check_step_start(current_time, self._state.t)
        instant = self._instant_at(current_time + step_size)
        rail = instant.rail_kinematics(self._rail)
        self._state, wheel = self._model.step(self._state, step_size, rail,
                                              self._ground.copy(), warm=self.warm_steps)
        self._publish(instant, wheel, rail)

    slave.CosimVehicle._advance = advance
    try:
        yield
    finally:
        slave.CosimVehicle._advance = current


@contextmanager
def _earlier_monolithic_outputs() -> Iterator[None]:
    """Every monolithic step's per-vehicle outputs built, as they were before they were
    built when first read."""
    from cosim.monolithic.system import MonolithicSystem

    current = MonolithicSystem.step

    def step(self, state, h):
        new, outputs = current(self, state, h)
        outputs.vehicles  # noqa: B018  (built: the earlier cost)
        return new, outputs

    MonolithicSystem.step = step
    try:
        yield
    finally:
        MonolithicSystem.step = current


@contextmanager
def _earlier_run_file() -> Iterator[None]:
    """The run file's datasets looked up by name at every flush."""
    from cosim.results.writer import RunWriter

    current = RunWriter._sample_datasets

    def looked_up(self, f):
        self._datasets = {}
        return current(self, f)

    RunWriter._sample_datasets = looked_up
    try:
        yield
    finally:
        RunWriter._sample_datasets = current


EARLIER = {"vehicle-slave": ("cosim", _earlier_vehicle_slave),
           "monolithic-outputs": ("monolithic", _earlier_monolithic_outputs),
           "run-file": ("cosim", _earlier_run_file)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    parser.add_argument("--pairs", type=int, default=4, help="runs of each way, in turn")
    parser.add_argument("--case", choices=CASES, action="append",
                        help="cases to run (default: all)")
    args = parser.parse_args()
    for name in paper_case.LIBRARIES_OF_THE_RUN:
        importlib.import_module(name)
    runners: dict[str, Callable[[], float]] = {}
    for case in args.case or CASES:
        solver, earlier = EARLIER[case]
        if solver not in runners:
            runners[solver] = _runner(solver, args.duration)
            runners[solver]()  # one-time costs (imports, compiled kernels, FMU extraction)
        run = runners[solver]
        ratios = []
        print(f"\n{case} ({solver}, {args.duration:g} s simulated, CPU time a run):")
        best = {"current": float("inf"), "earlier": float("inf")}
        for pair in range(args.pairs):
            times = {}
            # in turn, and which goes first alternates: a run's place in the pair cancels
            for way in ("earlier", "current") if pair % 2 == 0 else ("current", "earlier"):
                if way == "earlier":
                    with earlier():
                        times[way] = run()
                else:
                    times[way] = run()
                best[way] = min(best[way], times[way])
            ratios.append(times["current"] / times["earlier"])
            print(f"  pair {pair + 1}: current {times['current']:6.2f} s, earlier "
                  f"{times['earlier']:6.2f} s, ratio {ratios[-1]:.3f}", flush=True)
        print(f"  ratio current / earlier: median of the pairs {statistics.median(ratios):.3f} "
              f"(range {min(ratios):.3f}-{max(ratios):.3f}), of the best runs "
              f"{best['current'] / best['earlier']:.3f}")


if __name__ == "__main__":
    main()
