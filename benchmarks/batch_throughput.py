"""Sweep throughput on a LocalCluster with one and with two worker processes.

The case runner is :func:`cosim.batch.testing.oscillator_runner`: CPU-bound and shaped like
a real case (implicit Newmark stepping of a 60-DOF structure over the paper's 13.6 s analysis
window, three solves per macro step as a coupling loop does, an HDF5 result with the
response history, scenario and record files written through the same sweep machinery), at a
macro step of 0.5 ms so that one case takes a second or two. Each cluster is started and
warmed up (imports done in every worker) before the clock starts, so the times are those of
the sweep itself: submission, scheduling, the cases, result files, records and summary.

Printed: cases, seconds and cases per minute for each worker count, the mean wall time of a
case on its worker and the overhead (sweep time minus case time per worker: scheduling,
summary), the machine's load average, and the ratio of the two-worker to the one-worker
throughput (ideal: 2 on two idle cores; when other processes load the machine, the cases
themselves get slower with two workers, which the per-case time shows).

Both clusters stay up and the two sweeps are repeated in turn (best time of each kept), so a
burst of load from other processes on the shared machine does not decide the ratio.

Run: ``.venv/bin/python benchmarks/batch_throughput.py [--cases N] [--step S] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

from distributed import Client

from cosim.batch import dask_client, load_sweep, run_sweep
from cosim.batch.record import COMPLETED
from cosim.paths import REPO_ROOT


def write_sweep(folder: Path, cases: int, step_s: float) -> Path:
    """A sweep of ``cases`` earthquake start times on the paper case, oscillator runner."""
    starts = [round(0.5 * k, 3) for k in range(cases)]
    path = folder / "sweep.toml"
    path.write_text(
        f'[sweep]\nname = "throughput"\nbase = "{REPO_ROOT / "examples" / "paper.toml"}"\n'
        'runner = "cosim.batch.testing:oscillator_runner"\n'
        'metrics = "cosim.batch.testing:read_metrics_file"\n'
        f'[fixed]\n"solver.step_s" = {step_s}\n'
        f'[parameters]\n"earthquake.start_s" = {starts}\n',
        encoding="utf-8",
    )
    return path


def _warm_up() -> None:
    import cosim.batch.testing  # noqa: F401


def timed_sweep(client: Client, sweep_path: Path, out: Path) -> tuple[float, float]:
    """Seconds for the whole sweep on ``client``'s cluster, into the fresh folder ``out``,
    and the sum of the cases' own wall times on their workers [s]."""
    sweep = load_sweep(sweep_path)
    begin = time.perf_counter()
    outcome = run_sweep(sweep, out, client=client)
    elapsed = time.perf_counter() - begin
    if outcome.count(COMPLETED) != len(sweep.cases):
        raise RuntimeError(f"only {outcome.count(COMPLETED)} of {len(sweep.cases)} completed")
    return elapsed, sum(r.wall_time_s for r in outcome.records)


def main() -> None:
    """Measure and print the two throughputs (best of the repetitions) and their ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=8, help="cases per sweep (default 8)")
    parser.add_argument("--step", type=float, default=0.0005, help="macro step [s]")
    parser.add_argument("--repeat", type=int, default=2, help="interleaved repetitions")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, ExitStack() as stack:
        folder = Path(tmp)
        sweep_path = write_sweep(folder, args.cases, args.step)
        clients = {n: stack.enter_context(dask_client(workers=n)) for n in (1, 2)}
        best = {n: (math.inf, math.nan) for n in clients}
        load_before = os.getloadavg()[0]
        for repetition in range(args.repeat):
            for n, client in clients.items():
                client.run(_warm_up)
                out = folder / f"out-{n}-{repetition}"
                best[n] = min(best[n], timed_sweep(client, sweep_path, out))
        load_after = os.getloadavg()[0]
    rates = {n: 60.0 * args.cases / seconds for n, (seconds, _) in best.items()}
    for n, (seconds, case_seconds) in best.items():
        print(f"{n} worker{'s' if n > 1 else ' '}: {args.cases} cases in {seconds:6.2f} s "
              f"= {rates[n]:6.2f} cases/min; {case_seconds / args.cases:.2f} s per case on its "
              f"worker; overhead {seconds - case_seconds / n:+.2f} s (best of {args.repeat})")
    print(f"1-minute load average before/after: {load_before:.2f} / {load_after:.2f} "
          f"on {os.cpu_count()} cores")
    print(f"throughput ratio, 2 workers / 1 worker: {rates[2] / rates[1]:.2f}")


if __name__ == "__main__":
    main()
