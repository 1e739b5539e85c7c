"""The bridge FMU's coupling iteration with its discrete inputs set only when changed, against
set at every iteration, interleaved in one co-simulated run.

The master sets an FMU's Integer and Boolean inputs only when they differ from what the
instance holds (:mod:`cosim.master.held_inputs`); for the bridge those are the 80 contact
slots' ``active`` flags and track numbers, which change only when a wheel enters or leaves
the deck. This runs the paper case (ten vehicles, the earthquake) co-simulated for
``--duration`` s and, macro step by macro step in turn, lets the bridge FMU's iterations
(its inputs set, its step, its outputs read) go as they do, or first forgets what the
instance holds, so that every input is set as before the change. The FMU receives the same
values either way, so the run is that of the case. Printed: the wall time per bridge
iteration each way (the first ten macro steps untimed: the first loads the bridge's compiled
kernels), their ratio (below 1: leaving the unchanged calls out is faster) and the share of
the discrete set calls left out in the steps that keep what the instance holds. Both ways see
the same machine within milliseconds of each other; the machine's speed still scatters the
per-call times of single runs, less their ratio.

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/discrete_inputs.py``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import paper_case  # the paper case's plan

from cosim.master import held_inputs
from cosim.study import cosim_backend
from cosim.study.run import run_plan

#: macro steps left out of the times: the first loads the compiled kernels of the bridge
_UNTIMED = 10


class _Timed:
    """Wall time of the bridge's iterations, the held inputs used in even macro steps and
    forgotten in odd ones."""

    def __init__(self) -> None:
        self.seconds = {True: 0.0, False: 0.0}
        self.calls = {True: 0, False: 0}
        self.using = True

    def wrap(self, fmu) -> None:
        advance, held = fmu.advance, fmu._held
        clock = time.perf_counter

        def timed(t: float, h: float) -> None:
            step = round(t / h)
            use = self.using = step % 2 == 0
            begin = clock()
            if not use:
                held.forget()
            advance(t, h)
            if step >= _UNTIMED:
                self.seconds[use] += clock() - begin
                self.calls[use] += 1

        fmu.advance = timed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0,
                        help="simulated seconds from the first vehicle entering [s]")
    args = parser.parse_args()
    timed = _Timed()
    counts = {"left out": 0, "set": 0}
    unchanged = held_inputs.HeldInputs.unchanged

    def counted(self, k, values):
        out = unchanged(self, k, values)
        if timed.using:
            counts["left out" if out else "set"] += 1
        return out

    held_inputs.HeldInputs.unchanged = counted
    rollback = cosim_backend.DiscardNotingFmu.expect_rollback

    def expect_rollback(self, value: bool) -> None:
        rollback(self, value)
        if self.name == "bridge":
            timed.wrap(self)

    cosim_backend.DiscardNotingFmu.expect_rollback = expect_rollback
    plan = paper_case._plan(10, args.duration, "cosim")
    with tempfile.TemporaryDirectory() as tmp:
        run_plan(plan, Path(tmp) / "run.h5", solver="cosim",
                 base_dir=paper_case.SCENARIO.parent)
    per_call = {k: 1e6 * timed.seconds[k] / max(timed.calls[k], 1) for k in (True, False)}
    share = counts["left out"] / max(sum(counts.values()), 1)
    print(f"bridge FMU iteration, {timed.calls[True] + timed.calls[False]} of them in "
          f"{plan.n_steps} macro steps: {per_call[True]:.1f} µs with the unchanged discrete "
          f"inputs left out, {per_call[False]:.1f} µs with every input set; ratio "
          f"{per_call[True] / per_call[False]:.3f}; {100 * share:.1f} % of the discrete set "
          "calls left out where the instance's values are kept")


if __name__ == "__main__":
    main()
