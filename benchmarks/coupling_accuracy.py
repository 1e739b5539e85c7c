"""Coupling accuracy: co-simulation error against macro step, by coupling scheme.

Scenario (the paper's, reduced): three Pioneer vehicles on track 1 of the curved paper
bridge (fronts 80, 55 and 30 m past the bridge start, every wheel on the deck), rigid
contact, under the Managua 1972 aftershock (RSN 96, E–W/N–S/vertical, read from
``../shared/ground-motions`` when present, else the project's synthetic default record) from
``--offset`` seconds of the record on (around its strongest shaking), bridge at rest and
vehicles in equilibrium at the window start, over ``--duration`` seconds; the record is
tapered in (sin², 0.05 s) so that the at-rest start is consistent with the ground load.

For macro steps 0.5, 1, 2 and 4 ms it runs explicit Gauss–Seidel, implicit Gauss–Seidel with
IQN-ILS and implicit Gauss–Seidel with interface-Jacobian Newton (the bridge and vehicle
slave classes in-process, :mod:`cosim.monolithic.slave_process`), and measures each signal's
largest difference from a monolithic solution at a step eight times finer than the finest
macro step, over the reference's peak: deck-midpoint vertical and radial displacement, the
worst wheel's P and Q; and the coupling error alone, the largest of these four differences
from the monolithic solution at the same macro step (also run and listed). It prints
iterations per step and wall time, then the largest macro step at which explicit coupling
stays stable for rigid and for Hertzian contact (doubling from 0.5 ms up to 64 ms; stable:
the run completes with every P within 0–3 times its static value), with its error there
against implicit coupling at the same step. Writes
``docs/coupling-accuracy.png`` (log–log plot) and prints the tables in Markdown.

Run: ``.venv/bin/python benchmarks/coupling_accuracy.py [--duration S] [--offset S]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from cosim.errors import CosimError
from cosim.master import make_scheme
from cosim.monolithic.comparison import (
    TrainHistory,
    cosimulate,
    implicit_gauss_seidel,
    relative_error,
    simulate_monolithic,
)
from cosim.monolithic.train_setup import TrainOnBridge

STEPS_MS = (0.5, 1.0, 2.0, 4.0)
REFINEMENT = 8
SIGNALS = ("mid_vertical", "mid_radial", "wheel_p", "wheel_q")
SCHEMES = ("explicit GS", "implicit GS + IQN-ILS", "implicit GS + Newton")
MONOLITHIC = "monolithic"
ROOT = Path(__file__).resolve().parents[1]


def ground_motion(offset: float):
    """Ground acceleration callable (east, north, up) [m/s²] and its description."""
    from cosim.ground_motion.motion import GroundMotion
    from cosim.ground_motion.synthetic import default_motion
    from cosim.paths import ground_motion_dir

    folder = ground_motion_dir()
    names = [f"RSN96_MANAGUA_B-ESO{c}.AT2" for c in ("090", "180", "DWN")]
    if folder is not None and all((Path(folder) / n).is_file() for n in names):
        motion = GroundMotion.from_files([Path(folder) / n for n in names])
        label = "Managua 1972 aftershock, RSN 96 (E-W, N-S, vertical)"
    else:
        motion = default_motion()
        label = "synthetic default record (Managua files not found)"
    return _Window(motion, offset), (f"{label}, from {offset:g} s of the record, "
                                     f"tapered in over {RAMP_S:g} s")


RAMP_S = 0.05
"""Length of the sin² taper at the window start [s] (zero value and slope at t = 0, so the
bridge's at-rest initial state is consistent with the ground load)."""


class _Window:
    """The motion from ``offset`` seconds of the record on, tapered in over ``RAMP_S``
    (picklable, for the slaves' state copies)."""

    def __init__(self, motion, offset: float) -> None:
        self.motion, self.offset = motion, offset

    def __call__(self, t: float) -> np.ndarray:
        ramp = np.sin(0.5 * np.pi * min(t / RAMP_S, 1.0)) ** 2
        return ramp * self.motion.sample(np.array([t + self.offset]))[0]


def scheme(name: str):
    if name == "explicit GS":
        return make_scheme("gauss-seidel", False)
    acceleration = "iqn-ils" if "IQN" in name else "newton"
    return implicit_gauss_seidel(1e-10, acceleration=acceleration)


def stable(history: TrainHistory) -> bool:
    static = history.wheel_p[0]
    p = history.wheel_p
    return bool(np.all(np.isfinite(p)) and np.all(p > 0) and np.all(p < 3 * static))


def try_run(case: TrainOnBridge, name: str, h: float, n: int) -> TrainHistory | None:
    """The run of scheme ``name``, or None when the explicit scheme is unstable at ``h``
    (a physics step fails, or the wheel loads leave (0, 3·static)). An implicit scheme's
    failure is an error, not instability: it propagates."""
    if name != "explicit GS":
        return cosimulate(case, scheme(name), h, n)
    try:
        history = cosimulate(case, scheme(name), h, n)
    except Exception as exc:  # a diverging explicit run fails inside a physics step
        print(f"    {name} at {h * 1e3:g} ms failed: {type(exc).__name__}: {exc}"[:200])
        return None
    return history if stable(history) else None


def accuracy(case: TrainOnBridge, duration: float) -> tuple[dict, dict]:
    h_ref = STEPS_MS[0] * 1e-3 / REFINEMENT
    reference = simulate_monolithic(case.monolithic(), h_ref, round(duration / h_ref))
    print(f"reference: monolithic, h = {h_ref * 1e3:g} ms, {reference.iterations.mean():.2f} "
          f"Newton iterations per step, {reference.wall_seconds:.1f} s")
    rows = {}
    same_step = {}
    for h_ms in STEPS_MS:
        h = h_ms * 1e-3
        mono = simulate_monolithic(case.monolithic(), h, round(duration / h))
        same_step[h_ms] = mono
        rows[(MONOLITHIC, h_ms)] = {
            **relative_error(mono, reference.every(round(h / h_ref))), "coupling": 0.0,
            "iterations": float(mono.iterations.mean()), "seconds": mono.wall_seconds}
    for name in SCHEMES:
        for h_ms in STEPS_MS:
            h = h_ms * 1e-3
            n = round(duration / h)
            history = try_run(case, name, h, n)
            if history is None:
                rows[(name, h_ms)] = None
                continue
            errors = relative_error(history, reference.every(round(h / h_ref)))
            coupling = max(relative_error(history, same_step[h_ms]).values())
            rows[(name, h_ms)] = {**errors, "coupling": coupling,
                                  "iterations": float(history.iterations.mean()),
                                  "seconds": history.wall_seconds}
            print(f"  {name:24s} H = {h_ms:4g} ms  " +
                  "  ".join(f"{k} {v:.3e}" for k, v in errors.items()) +
                  f"  coupling {coupling:.2e}  it/step {history.iterations.mean():5.2f}  "
                  f"{history.wall_seconds:6.1f} s")
    return rows, {"h_ms": h_ref * 1e3, "seconds": reference.wall_seconds,
                  "peaks": {s: float(np.max(np.abs(getattr(reference, s)))) for s in SIGNALS}}


def explicit_limit(case: TrainOnBridge, duration: float) -> dict:
    """Largest stable explicit macro step (doubling from 0.5 ms) and its error there against
    implicit Gauss–Seidel (IQN-ILS) at the same step, or why that implicit run failed."""
    best = None
    h_ms = 0.5
    while h_ms <= 64.0:
        h = h_ms * 1e-3
        n = max(round(duration / h), 10)
        explicit = try_run(case, "explicit GS", h, n)
        if explicit is None:
            break
        best = (h_ms, explicit, n)
        h_ms *= 2
    if best is None:
        return {"largest_stable_ms": None}
    h_ms, explicit, n = best
    out = {"largest_stable_ms": h_ms, "first_unstable_ms": h_ms * 2 if h_ms < 64 else None}
    try:
        implicit = cosimulate(case, scheme("implicit GS + IQN-ILS"), h_ms * 1e-3, n)
    except CosimError as exc:  # e.g. a vehicle step failing on an iterate at so long a step
        return {**out, "implicit_failed": f"{type(exc).__name__}: {exc}"}
    return {**out, "error_vs_implicit": relative_error(explicit, implicit)}


def markdown(rows: dict) -> str:
    lines = ["| solver | H [ms] | midspan vertical | midspan radial | P (worst wheel) | "
             "Q (worst wheel) | coupling error | iterations/step | wall time [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (name, h_ms), row in rows.items():
        if row is None:
            lines.append(f"| {name} | {h_ms:g} | unstable | | | | | | |")
            continue
        lines.append(f"| {name} | {h_ms:g} | " +
                     " | ".join(f"{row[s]:.2e}" for s in SIGNALS) +
                     f" | {row['coupling']:.1e} | {row['iterations']:.2f} | "
                     f"{row['seconds']:.1f} |")
    return "\n".join(lines)


def slopes(rows: dict) -> dict:
    out = {}
    for name in (MONOLITHIC, *SCHEMES):
        for s in SIGNALS:
            pts = [(h, rows[(name, h)][s]) for h in STEPS_MS if rows[(name, h)] is not None]
            if len(pts) >= 2:
                x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
                out[f"{name}: {s}"] = float(np.polyfit(x, y, 1)[0])
    return out


def plot(rows: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(15, 3.8), sharex=True)
    labels = {"mid_vertical": "midspan vertical", "mid_radial": "midspan radial",
              "wheel_p": "P (worst wheel)", "wheel_q": "Q (worst wheel)"}
    for ax, s in zip(axes, SIGNALS, strict=True):
        for name, marker in zip((MONOLITHIC, *SCHEMES), "xos^", strict=True):
            pts = [(h, rows[(name, h)][s]) for h in STEPS_MS if rows[(name, h)] is not None]
            if pts:
                ax.loglog(*zip(*pts, strict=True), marker=marker, label=name)
        h = np.array(STEPS_MS)
        low = min(r[s] for r in rows.values() if r)
        ax.loglog(h, low * h / h[0], "k:", lw=0.8, label="slope 1")
        ax.loglog(h, low * (h / h[0]) ** 2, "k--", lw=0.8, label="slope 2")
        ax.set_title(labels[s])
        ax.set_xlabel("macro step H [ms]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("max |error| / peak")
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.2, help="simulated time [s]")
    parser.add_argument("--offset", type=float, default=1.8, help="record time at t = 0 [s]")
    parser.add_argument("--vehicles", type=int, default=3)
    parser.add_argument("--stability-duration", type=float, default=0.32)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args()
    ground, label = ground_motion(args.offset)
    print(f"ground motion: {label}")
    started = time.perf_counter()
    case = TrainOnBridge(n_vehicles=args.vehicles, s_front0=80.0, ground_acc=ground)
    rows, reference = accuracy(case, args.duration)
    print("\n" + markdown(rows) + "\n")
    fitted = slopes(rows)
    for k, v in fitted.items():
        print(f"fitted slope {k}: {v:.2f}")
    limits = {}
    for contact in ("rigid", "hertz"):
        c = TrainOnBridge(n_vehicles=args.vehicles, s_front0=80.0, ground_acc=ground,
                          contact=contact)
        limits[contact] = explicit_limit(c, args.stability_duration)
        print(f"explicit GS, {contact} contact: {json.dumps(limits[contact])}")
    plot(rows, ROOT / "docs" / "coupling-accuracy.png",
         f"{args.vehicles} vehicles, curved bridge, {label}, {args.duration:g} s; reference "
         f"monolithic at {reference['h_ms']:g} ms")
    print(f"total wall time {time.perf_counter() - started:.0f} s")
    if args.json:
        args.json.write_text(json.dumps({
            "ground_motion": label, "duration_s": args.duration, "reference": reference,
            "rows": [{"scheme": n, "h_ms": h, **(r or {"unstable": True})}
                     for (n, h), r in rows.items()],
            "slopes": fitted, "explicit_limits": limits}, indent=1, default=float))


if __name__ == "__main__":
    main()
