"""The paper case with both solvers: wall time, real-time factor and where the time goes.

Runs ``examples/paper.toml`` (case "coupled": ten vehicles, the 207 m bridge, the
three-component record, first vehicle entering to last leaving) with the co-simulation and
with the monolithic solver, then the co-simulation with 20 vehicles, each in its own process
(so that each run's peak memory is its own), and prints the five figures of the performance
targets:

1. real-time factor of the co-simulation, simulated / wall time (target ≥ 1);
2. monolithic wall time / simulated time (target ≤ 1/3);
3. co-simulation wall time / monolithic wall time (target ≤ 2);
4. co-simulation wall time per macro step with 20 vehicles / with 10 (target ≤ 2.1; per
   step, since the longer train also takes longer to cross);
5. peak memory (resident set) of the co-simulation process, plus that of its worker process
   when the scenario runs vehicle FMUs in one (``solver.cores = 2`` in the paper case)
   (target ≤ 1 GB);

plus the macro steps, the iterations per step with their tolerance (the co-simulation's
coupling iterations from its run file; the monolithic solver's Newton iterations of the
contact solve, counted on ``MonolithicSystem.step``), for the monolithic run where its
wall time goes (the set-up before its first step, its steps with the recording between
them, the close after the last, timed on ``MonolithicSystem.step``), the same phases for the
co-simulation with a macro step's parts by the master's own timers (timed on
``ImplicitScheme.step``: the bridge FMU, the vehicle FMUs in the master, the master's
posting of and wait for those in the worker process, its own work — accelerations,
convergence, the sweep's inputs, the FMU states — and what lies between two steps, the
recording), and a profile summary per run: the
process's own time (cProfile) by where it is spent — vehicle physics, bridge physics, FMU
slave adapters, FMI calls (FMPy and the pythonfmu wrapper), master, recording — and the top
entries (of the master's process: the vehicle FMUs in a worker process are not in it, and
the master's wait for them shows as ``remote.py`` entries). Profiling slows a run down; the
wall times are from runs without the profiler,
the profile from a second, shorter run (``--profile-duration``). Each timed run is the
first in its process, as a single ``cosim run``, and so includes the process's one-time
costs (numba's compiled kernels loaded from its cache, the FMUs' first instantiation: about
0.45 s for the co-simulation, 0.4–1 s for the monolithic solver, less than the machine's
scatter between runs); ``--warm-up`` times each after a short run of the same case
(:data:`WARM_UP_S`) in its process, as further runs of a batch in one process.

The study runner is resolved when the benchmark runs (``cosim.study.run``), so that this file
does not depend on the runner's internals beyond ``plan_run`` / ``run_plan``.

Run: ``.venv/bin/python benchmarks/paper_case.py [--duration S] [--vehicles-scaling 20]
[--repeat N]``. This machine is shared and its speed scatters from run to run; ``--repeat N``
runs the whole set N times in turn and prints every round's figures and their median.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib
import json
import pstats
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "paper.toml"

#: where a function's own time is counted, by the first matching part of its file name
CATEGORIES = (
    ("vehicle physics", ("vehicle_fmu/",), ("cosim_vehicle_slave",)),
    ("bridge physics", ("bridge_fmu/",), ("cosim_bridge_slave",)),
    ("FMU slave adapters", ("cosim_vehicle_slave", "cosim_bridge_slave", "pythonfmu/"), ()),
    ("FMI calls (FMPy, ctypes)", ("fmpy/", "ctypes/"), ()),
    ("recording (results, HDF5)", ("cosim/results/", "h5py/", "cosim/study/signals"), ()),
    ("master", ("cosim/master/",), ()),
    ("monolithic solver", ("cosim/monolithic/",), ()),
    ("numpy / scipy", ("numpy/", "scipy/"), ()),
)


def _category(filename: str) -> str:
    name = filename.replace("\\", "/")
    for label, include, exclude in CATEGORIES:
        if any(part in name for part in include) and not any(p in name for p in exclude):
            return label
    return "other" if not name.startswith("~") else "built-ins"


def profile_summary(stats: pstats.Stats, top: int) -> dict:
    """Own time by category [s] and the ``top`` functions by own time."""
    by_category: dict[str, float] = {}
    rows = []
    for (filename, line, func), (_, _, own, cumulative, _) in stats.stats.items():
        label = _category(filename)
        by_category[label] = by_category.get(label, 0.0) + own
        rows.append((own, cumulative, f"{Path(filename).name}:{line}({func})"))
    rows.sort(reverse=True)
    return {"categories": dict(sorted(by_category.items(), key=lambda kv: -kv[1])),
            "top": rows[:top]}


def _plan(n_vehicles: int, duration: float | None, solver: str):
    from cosim.scenario.config import load_scenario
    from cosim.study.setup import plan_run

    overrides = {"train.vehicles": n_vehicles, "solver.kind": solver}
    if duration is not None:
        overrides["solver.duration_s"] = duration
    return plan_run(load_scenario(SCENARIO).with_overrides(overrides))


def _iterations(path: Path) -> float | None:
    from cosim.results.reader import RunFile

    run = RunFile(path)
    if not run.has("coupling/iterations"):
        return None
    return float(run.signal("coupling/iterations").mean())


LIBRARIES_OF_THE_RUN = ("scipy.signal", "scipy.stats", "scipy.optimize", "scipy.integrate")
"""Imported before the clock starts: the ground-motion functions import them on first use
(so that the command line starts without them, ``benchmarks/startup.py``), and the wall
time measured here is the run's, not Python's imports, as before that change."""


WARM_UP_S = 0.05
"""Simulated time [s] of the short run of the same case before the clock starts with
``--warm-up``, so that the wall time is that of a run in a process that has run one before:
the process's one-time costs are the warm-up's, printed apart."""


class _NewtonCount:
    """Counts the monolithic solver's contact-solve iterations (its run file keeps none)
    and notes when its first step starts and its last ends (``first``, ``last``:
    ``time.perf_counter()`` values, None before a step): wraps ``MonolithicSystem.step``
    while inside."""

    def __enter__(self) -> _NewtonCount:
        from cosim.monolithic import system

        self.steps, self.iterations = 0, 0
        self.first: float | None = None
        self.last: float | None = None
        self._owner, self._step = system.MonolithicSystem, system.MonolithicSystem.step

        def counted(inner, state, h):
            if self.first is None:
                self.first = time.perf_counter()
            new, outputs = self._step(inner, state, h)
            self.last = time.perf_counter()
            self.steps += 1
            self.iterations += outputs.iterations
            return new, outputs

        self._owner.step = counted
        return self

    def __exit__(self, *exc: object) -> None:
        self._owner.step = self._step

    def per_step(self) -> float | None:
        return self.iterations / self.steps if self.steps else None


class _MacroStepClock:
    """Where a co-simulated macro step's wall time goes, by the master's own timers: wraps
    ``ImplicitScheme.step`` while inside, and keeps its wall time and the per-subsystem
    seconds of its :class:`~cosim.master.schemes.StepDiagnostics` (each subsystem's
    inputs, step and outputs; for an FMU in the worker process the master's share: posting
    the step and waiting for it), and when the first step starts and the last ends
    (``first``, ``last``: ``time.perf_counter()`` values). A few clock readings a step: the
    run's own timers, without a profiler's distortion."""

    def __enter__(self) -> _MacroStepClock:
        from cosim.master import implicit
        from cosim.master.remote import RemoteFmu

        self.steps, self.step_s = 0, 0.0
        self.seconds: dict[str, float] = {}
        self.first: float | None = None
        self.last: float | None = None
        self._owner, self._step = implicit.ImplicitScheme, implicit.ImplicitScheme.step

        def timed(scheme, n, t, h):
            begin = time.perf_counter()
            if self.first is None:
                self.first = begin
            diagnostics = self._step(scheme, n, t, h)
            self.last = time.perf_counter()
            self.steps += 1
            self.step_s += self.last - begin
            for sub, seconds in zip(scheme.system.subsystems, diagnostics.seconds,
                                    strict=True):
                part = _part_of(sub, RemoteFmu)
                self.seconds[part] = self.seconds.get(part, 0.0) + seconds
            return diagnostics

        self._owner.step = timed
        return self

    def __exit__(self, *exc: object) -> None:
        self._owner.step = self._step

    def breakdown(self) -> dict | None:
        """Per macro step [s]: the parts of :func:`_part_of`, the scheme's own work (the
        step's wall time less its subsystems': accelerations, convergence, the sweep's
        inputs, the states) and what lies between two steps (recording, observers); None
        without a step."""
        if not self.steps:
            return None
        per = {part: seconds / self.steps for part, seconds in sorted(self.seconds.items())}
        per["master: acceleration, convergence, inputs, states"] = (
            self.step_s / self.steps - sum(per.values()))
        if self.steps > 1:
            per["between steps: recording, observers"] = (
                (self.last - self.first) - self.step_s) / (self.steps - 1)
        return per


def _part_of(subsystem, remote_class: type) -> str:
    """The part of a macro step a subsystem's seconds count in."""
    if isinstance(subsystem, remote_class):
        return "vehicle FMUs in the worker (posting, waiting)"
    if subsystem.name.startswith("vehicle"):
        return "vehicle FMUs in the master"
    return f"{subsystem.name} FMU" if subsystem.name == "bridge" else subsystem.name


def one_run(solver: str, n_vehicles: int, duration: float | None, profile_duration: float,
            top: int, out: Path, warm_up: bool = False) -> None:
    """Run one case in this process (after a run of :data:`WARM_UP_S` with ``warm_up``)
    and write its figures as JSON to ``out``."""
    from cosim.study.run import run_plan

    for name in LIBRARIES_OF_THE_RUN:
        importlib.import_module(name)

    plan = _plan(n_vehicles, duration, solver)
    monolithic = solver == "monolithic"
    tolerance = plan.scenario.solver.contact_tolerance if monolithic \
        else plan.scenario.solver.tolerance
    with tempfile.TemporaryDirectory() as tmp:
        warmed = None
        if warm_up:
            short = _plan(n_vehicles, WARM_UP_S, solver)
            begin = time.perf_counter()
            run_plan(short, Path(tmp) / "warm-up.h5", solver=solver, base_dir=SCENARIO.parent)
            warmed = {"steps": short.n_steps, "wall_s": time.perf_counter() - begin}
        run_file = Path(tmp) / "run.h5"
        with _NewtonCount() as newton, _MacroStepClock() as clock:
            begin = time.perf_counter()
            run_plan(plan, run_file, solver=solver, base_dir=SCENARIO.parent)
            end = time.perf_counter()
        wall = end - begin
        iterations = newton.per_step() if monolithic else _iterations(run_file)
        phases, parts = None, None
        timer = newton if monolithic else clock
        if timer.first is not None:
            phases = {"setup_s": timer.first - begin, "steps_s": timer.last - timer.first,
                      "close_s": end - timer.last, "steps": timer.steps}
        if not monolithic:
            parts = clock.breakdown()
        summary = None
        if profile_duration > 0:
            short = _plan(n_vehicles, min(profile_duration, plan.n_steps * plan.step_s), solver)
            profiler = cProfile.Profile()
            profiler.enable()
            run_plan(short, Path(tmp) / "profiled.h5", solver=solver, base_dir=SCENARIO.parent)
            profiler.disable()
            summary = profile_summary(pstats.Stats(profiler), top)
    # kB on Linux; with vehicle FMUs in worker processes (solver.cores) the largest
    # worker's peak is added: the run's peak memory, an upper bound when they differ in time
    peak = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) * 1024
    out.write_text(json.dumps({
        "solver": solver, "vehicles": n_vehicles, "wall_s": wall,
        "simulated_s": plan.n_steps * plan.step_s, "macro_steps": plan.n_steps,
        "step_s": plan.step_s, "iterations_per_step": iterations, "tolerance": tolerance,
        "peak_bytes": peak, "warm_up": warmed, "phases": phases, "parts": parts,
        "profile": summary,
    }))


def _spawn(args: argparse.Namespace, solver: str, n_vehicles: int, out: Path) -> dict:
    cmd = [sys.executable, __file__, "--one", solver, str(n_vehicles), str(out),
           "--profile-duration", str(args.profile_duration), "--top", str(args.top)]
    if args.warm_up:
        cmd.append("--warm-up")
    if args.duration is not None:
        cmd += ["--duration", str(args.duration)]
    subprocess.run(cmd, check=True, cwd=ROOT)
    return json.loads(out.read_text())


def _report(run: dict) -> None:
    print(f"\n{run['solver']}, {run['vehicles']} vehicles: {run['macro_steps']} macro steps of "
          f"{run['step_s'] * 1e3:g} ms ({run['simulated_s']:.2f} s simulated) in "
          f"{run['wall_s']:.1f} s wall, {run['wall_s'] / run['macro_steps'] * 1e3:.2f} ms per "
          f"step, peak memory {run['peak_bytes'] / 2**20:.0f} MiB")
    warm_up = run.get("warm_up")
    if warm_up:
        print(f"  after a warm-up run of {warm_up['steps']} steps in {warm_up['wall_s']:.2f} s "
              "(with the process's one-time costs)")
    phases = run.get("phases")
    if phases:
        print(f"  set-up to the first step {phases['setup_s']:.2f} s, the steps with their "
              f"recording {phases['steps_s'] / phases['steps'] * 1e3:.2f} ms each, the close "
              f"after the last {phases['close_s']:.2f} s")
    parts = run.get("parts")
    if parts:
        print("  a macro step by the master's timers [ms]:")
        for label, seconds in parts.items():
            print(f"    {label:52s} {seconds * 1e3:7.3f}")
    if run["iterations_per_step"] is not None:
        what = ("Newton iterations of the contact solve" if run["solver"] == "monolithic"
                else "coupling iterations")
        print(f"  {what} per step: {run['iterations_per_step']:.2f} (tolerance "
              f"{run['tolerance']:g})")
    profile = run["profile"]
    if profile:
        total = sum(profile["categories"].values())
        print(f"  profile (own time, {total:.1f} s):")
        for label, seconds in profile["categories"].items():
            print(f"    {label:28s} {seconds:8.2f} s {100 * seconds / total:5.1f} %")
        print("  top entries (own, cumulative [s]):")
        for own, cumulative, name in profile["top"]:
            print(f"    {own:8.2f} {cumulative:8.2f}  {name}")


def _figures(cosim: dict, mono: dict, longer: dict | None, n_long: int
             ) -> list[tuple[str, float, str]]:
    """The five target figures of one round: (label, value, target)."""
    rows = [
        ("co-simulation real-time factor", cosim["simulated_s"] / cosim["wall_s"], ">= 1"),
        ("monolithic wall / simulated time", mono["wall_s"] / mono["simulated_s"], "<= 0.333"),
        ("co-simulation / monolithic wall time", cosim["wall_s"] / mono["wall_s"], "<= 2"),
    ]
    if longer is not None:
        ratio = ((longer["wall_s"] / longer["macro_steps"])
                 / (cosim["wall_s"] / cosim["macro_steps"]))
        rows.append((f"{n_long} / 10 vehicles, cost per step", ratio, "<= 2.1"))
    rows.append(("co-simulation peak memory [GB]", cosim["peak_bytes"] / 1e9, "<= 1"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, help="simulate only this long [s]")
    parser.add_argument("--profile-duration", type=float, default=1.0,
                        help="length of the profiled run [s] (0: no profile)")
    parser.add_argument("--vehicles-scaling", type=int, default=20,
                        help="train length of the scaling run (0: skip it)")
    parser.add_argument("--top", type=int, default=12, help="profile entries shown")
    parser.add_argument("--repeat", type=int, default=1,
                        help="rounds of the runs, one after the other (the figures of each "
                             "round and their median; the profile in the first round only)")
    parser.add_argument("--warm-up", action="store_true",
                        help="time each run after a short run of the same case in its "
                             "process (the process's one-time costs left out)")
    parser.add_argument("--one", nargs=3, metavar=("SOLVER", "VEHICLES", "OUT"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        solver, n, out = args.one
        one_run(solver, int(n), args.duration, args.profile_duration, args.top, Path(out),
                warm_up=args.warm_up)
        return
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k in range(args.repeat):
            if k:
                args.profile_duration = 0.0
            cosim = _spawn(args, "cosim", 10, tmp / f"cosim{k}.json")
            mono = _spawn(args, "monolithic", 10, tmp / f"mono{k}.json")
            longer = (_spawn(args, "cosim", args.vehicles_scaling, tmp / f"long{k}.json")
                      if args.vehicles_scaling else None)
            rounds.append((cosim, mono, longer))
            if args.repeat > 1:
                print(f"round {k + 1} of {args.repeat} done", file=sys.stderr)
    for k, runs in enumerate(rounds):
        if args.repeat > 1:
            print(f"\nround {k + 1}")
        for run in runs:
            if run is not None:
                _report(run)
    table = [_figures(*runs, args.vehicles_scaling) for runs in rounds]
    print("\nfigures (targets in brackets)")
    for row, (label, _, target) in enumerate(table[0]):
        values = [figures[row][1] for figures in table]
        shown = f"{values[0]:7.3f}" if len(values) == 1 else (
            "  ".join(f"{v:6.3f}" for v in values) + f"   median {statistics.median(values):.3f}")
        print(f"  {label:38s}{shown}  ({target})")


if __name__ == "__main__":
    main()
