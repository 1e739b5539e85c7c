"""Master overhead per FMU step: explicit Jacobi on a chain of ten C FMUs vs a bare loop.

Each FMU is the mass–spring test FMU; FMU k (k ≥ 2) receives the displacement of FMU k−1 as
its input ``u``. The bare loop calls fmi2SetReal, fmi2DoStep and fmi2GetReal of the same ten
FMU instances directly through ctypes, each input buffer being the previous FMU's output
buffer (no copy at all). The master runs the same system through
:class:`~cosim.master.execution.Execution` with explicit Jacobi and no observer, recording only
the connected outputs, and also with an in-memory recorder. Both are timed over the same
number of macro steps, best of several interleaved repetitions, in CPU time of the process
(``time.process_time``: on a shared machine, wall time also counts the time other processes
hold the core); printed: time per FMU step and the ratio.

Run: ``.venv/bin/python benchmarks/master_overhead.py [--steps N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import time

from fmpy.fmi2 import FMU2Slave

from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.extraction import extract_fmu, inspect_fmu
from cosim.master.fmu import FmuSubsystem
from cosim.master.observers import MemoryRecorder
from cosim.master.schemes import ExplicitJacobi
from cosim.master.system import ConnectionSpec
from cosim.master.testing.cfmu import build_mass_spring_fmu

N_FMUS = 10
STEP = 1e-3


def bare_loop(path, n_steps: int) -> float:
    """Seconds for ``n_steps`` macro steps of the chain calling the FMI functions directly."""
    md = inspect_fmu(path).model_description
    folder = extract_fmu(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmus, comps = [], []
    try:
        for k in range(N_FMUS):
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder),
                            modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=f"m{k}")
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.setReal([vr["x0"]], [1.0 if k == 0 else 0.0])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmus.append(fmu)
            comps.append(fmu.component)
        u_vr = (ctypes.c_uint * 1)(vr["u"])
        x_vr = (ctypes.c_uint * 1)(vr["x"])
        outputs = [(ctypes.c_double * 1)() for _ in range(N_FMUS)]
        for fmu, c, out in zip(fmus, comps, outputs, strict=True):
            fmu.dll.fmi2GetReal(c, x_vr, 1, out)
        set_real, do_step, get_real = (fmus[0].dll.fmi2SetReal, fmus[0].dll.fmi2DoStep,
                                       fmus[0].dll.fmi2GetReal)
        chain = [(comps[k], outputs[k - 1] if k else None, outputs[k]) for k in range(N_FMUS)]
        begin = time.process_time()
        for n in range(n_steps):
            t = n * STEP
            for c, source, _ in chain:
                if source is not None and set_real(c, u_vr, 1, source):
                    raise RuntimeError("fmi2SetReal failed")
            for c, _, out in chain:
                if do_step(c, t, STEP, 1):
                    raise RuntimeError("fmi2DoStep failed")
                if get_real(c, x_vr, 1, out):
                    raise RuntimeError("fmi2GetReal failed")
        return time.process_time() - begin
    finally:
        for fmu in fmus:
            fmu.terminate()
            fmu.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)


class _Timer(MemoryRecorder):
    """Measures the time between the first and the last recorded step."""

    def __init__(self, keep: bool) -> None:
        self.keep = keep

    def started(self, system, start_time, step_size, n_steps) -> None:
        super().started(system, start_time, step_size, n_steps)
        self.n_steps = n_steps

    def recorded(self, step, time_, system, diagnostics) -> None:
        if step == 0:
            self.begin = time.process_time()
        if self.keep:
            super().recorded(step, time_, system, diagnostics)
        if step == self.n_steps:
            self.seconds = time.process_time() - self.begin


def master_loop(path, n_steps: int, record: bool) -> float:
    """Seconds for ``n_steps`` macro steps of the same chain through the master."""
    subsystems = [FmuSubsystem(path, f"m{k}") for k in range(N_FMUS)]
    connections = [ConnectionSpec(f"m{k - 1}", "x", f"m{k}", "u") for k in range(1, N_FMUS)]
    system = CoupledSystem(subsystems, connections, {"m0": {"x0": 1.0}}, record=[])
    timer = _Timer(keep=record)
    Execution(system, ExplicitJacobi(), [timer]).run(n_steps * STEP, STEP)
    return timer.seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    path = build_mass_spring_fmu()
    times: dict[str, list[float]] = {"bare": [], "master": [], "recorded": []}
    for _ in range(args.repeat):  # interleaved, so a change of machine load hits all three
        times["bare"].append(bare_loop(path, args.steps))
        times["master"].append(master_loop(path, args.steps, False))
        times["recorded"].append(master_loop(path, args.steps, True))
    bare, master, recorded = (min(times[k]) for k in ("bare", "master", "recorded"))
    per = 1e6 / (args.steps * N_FMUS)
    print(f"chain of {N_FMUS} C FMUs, {args.steps} macro steps, best of {args.repeat}")
    print(f"bare loop           {bare * per:7.3f} us per FMU step")
    print(f"master (Jacobi)     {master * per:7.3f} us per FMU step")
    print(f"master + recorder   {recorded * per:7.3f} us per FMU step")
    print(f"ratio master / bare {master / bare:7.3f}")
    print(f"ratio with recorder {recorded / bare:7.3f}")


if __name__ == "__main__":
    main()
