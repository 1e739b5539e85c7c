"""How far the wheelsets run off the rail centre in the paper case, against a flange clearance.

The vehicle model has no flange (knife-edge rails, pure cones, as in the paper): a wheelset
is held on the rails by its creep forces only, and nothing stops it from running sideways.
Real wheels touch the rail with the flange after a flange clearance of a few millimetres
a side (about 3–5 mm for new profiles on a standard rail, up to about 9 mm worn), and the
Q/P of the model is only a derailment result while the wheelsets stay within it. This
script runs case (iii) of `examples/paper.toml` with the monolithic solver (the same
physics as the co-simulation, `docs/monolithic.md`; built as a monolithic study run builds
it) and prints, for each record, each wheelset's lateral position relative to the rails
under it, y_ws − (u_y,left + u_y,right)/2 [mm] (T frame, positive to the left;
``VehicleModel.wheelset_lateral_position``, what run files record as ``wheelset_dy``): its
steady value in the curve (the first step, train on the approach) and its largest
excursion from that value and largest absolute value while rigid contact holds (to the
first contact loss, after which the model has failed). `docs/study-results.md` quotes the output.

    .venv/bin/python examples/wheelset_excursion.py [RECORD ...]

RECORD is ``synthetic``, ``RSN96`` or ``RSN95`` (default: all three; the Managua records
are read from the shared ground motions, ``cosim.paths.ground_motion_dir``, and skipped
when they are not there). About 15 s per record.
"""

from __future__ import annotations

import sys

import numpy as np

from cosim.paths import REPO_ROOT, ground_motion_dir
from cosim.scenario import load_scenario
from cosim.study.ground import run_ground_motion
from cosim.study.monolithic_backend import monolithic_system
from cosim.study.setup import plan_run

RECORDS = {"synthetic": None, "RSN96": "RSN96_MANAGUA_B-ESO", "RSN95": "RSN95_MANAGUA_A-ESO"}
"""Record name -> PEER file prefix of its three components (090, 180, DWN)."""
THRESHOLDS_M = (0.01, 0.05, 0.1)
"""Excursions from the steady curving position [m] whose first passing is reported."""


def excursions(record: str) -> dict[str, object]:
    """Run case (iii) on ``record`` until the first contact loss (or the end) and return the
    wheelsets' relative lateral positions [m]: ``steady`` (n_vehicles, 4) at the first step,
    and the largest ``excursion`` from it and the largest ``absolute`` value, each with
    (vehicle, wheelset, τ [s], on the bridge), ``passed`` the τ [s] at which the excursion
    first passed each of :data:`THRESHOLDS_M` (``None``: not passed), and ``end`` τ [s] of
    the last step used."""
    scenario = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    prefix = RECORDS[record]
    if prefix is not None:
        scenario = scenario.with_overrides({
            "earthquake.record": "files",
            "earthquake.files": [f"{prefix}{c}.AT2" for c in ("090", "180", "DWN")]})
    plan = plan_run(scenario, "coupled")
    system = monolithic_system(plan, run_ground_motion(plan, REPO_ROOT / "examples"))
    state = system.initial_state()
    steady = None
    largest = {"excursion": (0.0, None), "absolute": (0.0, None)}
    passed: dict[float, float | None] = dict.fromkeys(THRESHOLDS_M)
    tau = -plan.entry_time_s
    for _ in range(plan.n_steps):
        state, out = system.step(state, plan.step_s)
        tau = out.t - plan.entry_time_s
        rel = np.array([model.wheelset_lateral_position(v, o.rail) for model, v, o
                        in zip(system.vehicles, state.vehicles, out.vehicles, strict=True)])
        if steady is None:
            steady = rel
        for key, values in (("excursion", rel - steady), ("absolute", rel)):
            m, w = np.unravel_index(np.argmax(np.abs(values)), values.shape)
            if abs(values[m, w]) > largest[key][0]:
                on = bool(out.vehicles[m].points.active[2 * w])
                largest[key] = (abs(values[m, w]), (m + 1, w + 1, tau, on))
        for limit in THRESHOLDS_M:
            if passed[limit] is None and largest["excursion"][0] > limit:
                passed[limit] = tau
        if any((v.normal_force <= 0).any() for v in state.vehicles):
            break  # rigid contact failed: what follows is not a result
    return {"steady": steady, **largest, "passed": passed, "end": tau}


def main(records: list[str]) -> None:
    folder = ground_motion_dir()
    for record in records:
        if RECORDS[record] is not None and (
                folder is None or not sorted(folder.glob(f"{RECORDS[record]}*.AT2"))):
            print(f"{record}: records not found, skipped")
            continue
        found = excursions(record)
        steady = found["steady"] * 1e3
        print(f"{record}: steady in the curve {steady.min():.1f} to {steady.max():.1f} mm "
              f"(wheelsets 1-4 of vehicle 1: {', '.join(f'{x:.1f}' for x in steady[0])})")
        for key in ("excursion", "absolute"):
            value, (m, w, tau, on) = found[key]
            where = "on the bridge" if on else "off the bridge"
            print(f"{record}: largest {key} {value * 1e3:.1f} mm (vehicle {m}, wheelset {w}, "
                  f"tau = {tau:.3f} s, {where})")
        crossings = ", ".join(
            f"{limit * 1e3:.0f} mm " + ("not passed" if tau is None else f"at tau = {tau:.3f} s")
            for limit, tau in found["passed"].items())
        print(f"{record}: excursion first passing {crossings}")
        print(f"{record}: to tau = {found['end']:.3f} s")


if __name__ == "__main__":
    main(sys.argv[1:] or list(RECORDS))
