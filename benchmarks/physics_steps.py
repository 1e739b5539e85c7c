"""Per-step cost of the physics: vehicle step, bridge step, rail compliance, FMU slaves.

The cases are those of the paper case: a vehicle on the bridge's curve (radius and cant of
``paper_bridge.toml``), 80 contact points on the 207 m bridge, macro step 2 ms. A coupled
macro step evaluates each subsystem a few times at the same end time (``--iterations``,
default 3) and then moves on; the vehicle and the bridge are timed that way, so the cost of
what is rebuilt once per macro step (vehicle trajectory frames, bridge rail operator) is
shared by the iterations, as in the co-simulation. The slaves are driven in-process through
``set_real``/``get_real`` of all their coupling variables, ``do_step`` and one state
save/restore per iteration (the rollback of an implicit scheme): the Python side of an FMI
call.

The vehicle is also timed as in a coupled run of the paper's train (``vehicle step (10,
cold)``): ten vehicles stepped in turn, three rounds a macro step, with 4 MB of other memory
traffic after each round (not timed), so that each step starts with less of its data in the
caches. It costs about a tenth more than the single vehicle's step, whose data stay cached
between its calls.

Each case runs once untimed first (numba loads its compiled kernels from the cache on the
first calls, about 0.3 s for the vehicle).

With ``--baseline REV`` the same measurements run, in the same invocation and interleaved,
on the physics packages of git revision REV (extracted to a temporary folder), and the
ratios baseline/current are printed together with the largest relative difference of the
results (the outputs of the last step of every case), which must be round-off.

On this 2-core machine shared with other processes, OpenBLAS's worker threads make the
small dense products (tens to hundreds of rows) many times slower than one thread does:
``--blas-threads 1`` runs the workers with ``OPENBLAS_NUM_THREADS=1`` (and the OpenMP and
MKL equivalents).

Times are CPU times of the process (``time.process_time``), best of ``--repeat`` runs: on
a shared machine, wall time also counts the time other processes hold the core.

Run: ``.venv/bin/python benchmarks/physics_steps.py [--baseline HEAD] [--steps N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("vehicle_fmu", "bridge_fmu")
H = 2e-3
N_CONTACTS = 80
#: per-step budgets of the paper case in real time at 2 ms steps (ten vehicles, one bridge,
#: a few coupling iterations): a few tens of µs per vehicle step, 100–200 µs per bridge step
BUDGET_US = {"vehicle": 50.0, "bridge": 200.0}


# -- the cases (run in the worker process, on whichever packages are on sys.path) ---------
def _vehicle_case(contact: str, steps: int, iterations: int) -> tuple[Callable, Callable]:
    from bridge_fmu.parameters import BridgeParameters
    from vehicle_fmu.contact_data import RailKinematics
    from vehicle_fmu.model import VehicleModel
    from vehicle_fmu.parameters import VehicleParameters
    from vehicle_fmu.track import Alignment

    bridge = BridgeParameters.paper()
    line = Alignment.circular(bridge.radius, 3000.0, cant=bridge.cant).track(0.0)
    model = VehicleModel(VehicleParameters.load("pioneer"), line, 33.33, 100.0, contact=contact)
    start = model.equilibrium_state()
    k = np.arange(8)

    def run() -> np.ndarray:
        state = start
        for n in range(steps):
            t = (n + 1) * H
            phase = np.maximum(t - 0.01 * k, 0.0)  # a wave reaching the wheels one by one
            rail = RailKinematics(
                np.column_stack([2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase)]),
                np.column_stack([8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase)]),
                np.column_stack([-3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase)]))
            acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
            for _ in range(iterations):
                new, wheel = model.step(state, H, rail, acc)
            state = new
        return np.concatenate([state.q, state.qd, wheel.force.ravel(),
                               wheel.floor_acceleration.ravel()])

    return run, lambda: steps * iterations


FLEET = 10
"""Vehicles of the fleet case: the paper's train."""

OTHER_TRAFFIC_MB = 4.0
"""Memory the fleet case streams through after each round of vehicle steps, standing for the
bridge step and the master's work between two steps of one vehicle in a coupled run."""


def _fleet_case(steps: int, iterations: int) -> tuple[Callable, Callable]:
    """Ten vehicles stepped in turn, ``iterations`` rounds per macro step (each round's rail
    inputs a little different, as the coupling iterations' are), with other memory traffic
    after each round: the conditions of a coupled run, where a vehicle's step finds little of
    its data (and of its arguments' Python objects) still in the caches. The inputs are
    formed beforehand and only the rounds of vehicle steps are timed (``run.timed_s``), not
    the traffic between them."""
    from bridge_fmu.parameters import BridgeParameters
    from vehicle_fmu.contact_data import RailKinematics
    from vehicle_fmu.model import VehicleModel
    from vehicle_fmu.parameters import VehicleParameters
    from vehicle_fmu.track import Alignment

    bridge = BridgeParameters.paper()
    line = Alignment.circular(bridge.radius, 3000.0, cant=bridge.cant).track(0.0)
    params = VehicleParameters.load("pioneer")
    models = [VehicleModel(params, line, 33.33, 400.0 - 25.0 * m) for m in range(FLEET)]
    starts = [m.equilibrium_state() for m in models]
    traffic = np.zeros(int(OTHER_TRAFFIC_MB * 2**20 / 8))
    k = np.arange(8)

    def inputs(n: int, it: int, m: int) -> RailKinematics:
        phase = np.maximum((n + 1) * H - 0.01 * k - 0.3 * m, 0.0) + 1e-3 * it
        return RailKinematics(
            np.column_stack([2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase)]),
            np.column_stack([8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase)]),
            np.column_stack([-3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase)]))

    rails = [[[inputs(n, it, m) for m in range(FLEET)] for it in range(iterations)]
             for n in range(steps)]
    ground = [np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
              for t in (np.arange(steps) + 1) * H]

    def touch() -> None:
        np.add(traffic, 1.0, out=traffic)

    def run() -> np.ndarray:
        states = list(starts)
        clock = time.process_time
        stepping = 0.0
        for n in range(steps):
            new = list(states)
            for it in range(iterations):  # as a coupling iteration: every vehicle, then more
                begin = clock()
                for m, model in enumerate(models):
                    new[m], wheel = model.step(states[m], H, rails[n][it][m], ground[n])
                stepping += clock() - begin
                touch()
            states = new
        run.timed_s = stepping
        return np.concatenate([s.q for s in states] + [wheel.force.ravel()])

    return run, lambda: steps * iterations * FLEET


def _bridge_points(length: float, n: int):
    from vehicle_fmu.contact_data import ContactPoints

    s0 = np.linspace(5.0, length - 15.0, n)
    y = np.tile([0.75, -0.75], n // 2)

    def points(step: int) -> ContactPoints:
        return ContactPoints(np.ones(n, dtype=np.int64), s0 + 30.0 * H * step,
                             np.full(n, 30.0), y, np.ones(n, dtype=bool))

    return points


def _bridge_case(integrator: str, steps: int, iterations: int) -> tuple[Callable, Callable]:
    from bridge_fmu.model import BridgeModel
    from bridge_fmu.parameters import BridgeParameters

    params = BridgeParameters.paper()
    model = BridgeModel(params, integrator=integrator)
    points = _bridge_points(params.length, N_CONTACTS)
    base = np.tile([0.0, 2e3, -7e4], (N_CONTACTS, 1))
    model.step(model.initial_state(), H, points(0), base, np.zeros(3))  # factorisation

    def run() -> np.ndarray:
        state = model.initial_state()
        for n in range(steps):
            t = (n + 1) * H
            forces = base * (1.0 + 0.1 * np.sin(20 * t + np.arange(N_CONTACTS)))[:, None]
            acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
            for _ in range(iterations):
                new, rail = model.step(state, H, points(n + 1), forces, acc)
            state = new
        return np.concatenate([rail.u.ravel(), rail.v.ravel(), rail.a.ravel()])

    return run, lambda: steps * iterations


def _compliance_case(integrator: str, steps: int) -> tuple[Callable, Callable]:
    from bridge_fmu.model import BridgeModel
    from bridge_fmu.parameters import BridgeParameters

    params = BridgeParameters.paper()
    model = BridgeModel(params, integrator=integrator)
    points = _bridge_points(params.length, N_CONTACTS)
    state = model.initial_state()
    model.rail_compliance(state, H, points(0))  # factorisations are built once per step size

    def run() -> np.ndarray:
        for n in range(steps):
            out = model.rail_compliance(state, H, points(n + 1))
        return out.ravel()

    return run, lambda: steps


def _slave_case(kind: str, steps: int, iterations: int) -> tuple[Callable, Callable]:
    if kind == "vehicle":
        from vehicle_fmu.cosim_vehicle_slave import CosimVehicle

        slave = CosimVehicle(instance_name="v")
        slave.s_front0 = 30.0
    else:
        from bridge_fmu.cosim_bridge_slave import CosimBridge

        slave = CosimBridge(instance_name="b", n_contacts=N_CONTACTS)
    slave.exit_initialization_mode()
    by_name = {v.name: v.value_reference for v in slave.vars.values()}
    inputs = [v.value_reference for v in slave.vars.values()
              if v.causality.name == "input" and type(v).__name__ == "Real"]
    outputs = [v.value_reference for v in slave.vars.values()
               if v.causality.name == "output" and type(v).__name__ == "Real"]
    n_in = len(inputs)
    if kind == "bridge":
        from bridge_fmu.parameters import BridgeParameters

        points = _bridge_points(BridgeParameters.paper().length, N_CONTACTS)
        active = [by_name[f"contact[{i + 1}].active"] for i in range(N_CONTACTS)]
        slave.set_boolean(active, [True] * N_CONTACTS)

    def values(n: int) -> list[float]:
        t = (n + 1) * H
        if kind == "vehicle":
            return list(1e-4 * np.sin(30 * t + np.arange(n_in)))
        pts = points(n + 1)
        per = np.column_stack([pts.s, pts.v, pts.y, np.zeros(N_CONTACTS),
                               np.full(N_CONTACTS, 2e3), np.full(N_CONTACTS, -7e4)])
        acc = [0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)]
        return list(per.ravel()) + acc

    order = inputs if kind == "vehicle" else (
        [by_name[f"contact[{i + 1}].{q}"] for i in range(N_CONTACTS)
         for q in ("s", "v", "y", "Fx", "Fy", "Fz")]
        + [by_name[f"ground.{q}"] for q in ("a_east", "a_north", "a_up")])

    start = slave._get_fmu_state()

    def run() -> np.ndarray:
        slave._set_fmu_state(start)  # each run steps from t = 0 (a slave refuses other starts)
        for n in range(steps):
            x = values(n)
            for it in range(iterations):
                saved = slave._get_fmu_state()
                slave.set_real(order, x)
                if not slave.do_step(n * H, H):
                    raise RuntimeError(f"{kind} slave step failed")
                out = slave.get_real(outputs)
                if it < iterations - 1:
                    slave._set_fmu_state(saved)
        return np.asarray(out, dtype=float)

    return run, lambda: steps * iterations


def _cases(steps: int, iterations: int) -> dict[str, tuple[Callable, Callable]]:
    return {
        "vehicle step (rigid)": _vehicle_case("rigid", steps, iterations),
        "vehicle step (hertz)": _vehicle_case("hertz", steps, iterations),
        "vehicle step (10, cold)": _fleet_case(steps, iterations),
        "bridge step (full)": _bridge_case("full", steps, iterations),
        "bridge step (modal 50)": _bridge_case("modal", steps, iterations),
        "rail_compliance (full)": _compliance_case("full", max(1, steps // 10)),
        "rail_compliance (modal)": _compliance_case("modal", max(1, steps // 10)),
        "vehicle slave iteration": _slave_case("vehicle", steps, iterations),
        "bridge slave iteration": _slave_case("bridge", steps, iterations),
    }


def worker(steps: int, iterations: int, repeat: int, out: Path) -> None:
    """Time every case (best of ``repeat``, after one untimed run that loads the compiled
    kernels from numba's cache) and write {case: [µs per call, result]}."""
    results = {}
    for name, (run, calls) in _cases(steps, iterations).items():
        run()
        best, value = np.inf, None
        for _ in range(repeat):
            begin = time.process_time()
            value = run()
            elapsed = time.process_time() - begin
            best = min(best, getattr(run, "timed_s", elapsed))
        results[name] = [best / calls() * 1e6, value.tolist()]
    out.write_text(json.dumps(results))


# -- the driver ----------------------------------------------------------------------------
def _extract(rev: str, folder: Path) -> None:
    archive = subprocess.run(["git", "archive", rev, *PACKAGES], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)


def _run_worker(path: Path | None, args: argparse.Namespace, out: Path) -> dict:
    env = dict(os.environ)
    if args.blas_threads:
        for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env[name] = str(args.blas_threads)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(path), env.get("PYTHONPATH", "")])
    subprocess.run([sys.executable, __file__, "--worker", str(out), "--steps", str(args.steps),
                    "--iterations", str(args.iterations), "--repeat", "1"],
                   env=env, check=True, cwd=path or ROOT)
    return json.loads(out.read_text())


def _relative_difference(a: list[float], b: list[float]) -> float:
    """Largest |a − b| over the largest |b|; NaN when the outputs differ in number (a slave
    whose variables changed between the revisions)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return float("nan")
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200, help="macro steps per case")
    parser.add_argument("--iterations", type=int, default=3, help="calls per macro step")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    parser.add_argument("--baseline", metavar="REV", help="git revision to compare with")
    parser.add_argument("--blas-threads", type=int, default=0,
                        help="BLAS threads of the workers (default: inherited)")
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        worker(args.steps, args.iterations, args.repeat, args.worker)
        return
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base_dir = None
        if args.baseline:
            base_dir = tmp / "baseline"
            base_dir.mkdir()
            _extract(args.baseline, base_dir)
        current, baseline = [], []
        for r in range(args.repeat):  # interleaved, so a change of machine load hits both
            current.append(_run_worker(None, args, tmp / f"current{r}.json"))
            if base_dir is not None:
                baseline.append(_run_worker(base_dir, args, tmp / f"baseline{r}.json"))
    print(f"{args.steps} macro steps of {H * 1e3:g} ms, {args.iterations} calls per step, "
          f"best of {args.repeat}; CPU time per call; BLAS threads: "
          f"{args.blas_threads or os.environ.get('OPENBLAS_NUM_THREADS', 'default')}")
    head = f"{'case':26s} {'now [us]':>10s}"
    if baseline:
        head += f" {args.baseline + ' [us]':>14s} {'speed-up':>9s} {'max rel diff':>13s}"
    print(head)
    for name in current[0]:
        now = min(run[name][0] for run in current)
        line = f"{name:26s} {now:10.1f}"
        if baseline:
            before = min(run[name][0] for run in baseline)
            diff = _relative_difference(current[0][name][1], baseline[0][name][1])
            line += f" {before:14.1f} {before / now:9.2f} {diff:13.2e}"
        print(line)
    for kind, budget in BUDGET_US.items():
        worst = max(min(run[n][0] for run in current) for n in current[0]
                    if n.startswith(f"{kind} step"))
        print(f"{kind} step / real-time budget ({budget:g} us): {worst / budget:.2f}")


if __name__ == "__main__":
    main()
