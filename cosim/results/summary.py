"""The summary of a run: its peak metrics, status and cost, as a mapping and as text."""

from __future__ import annotations

import math
from pathlib import Path

from cosim.results.labels import has_earthquake, run_end_s
from cosim.results.metrics import METRICS_VERSION, run_metrics
from cosim.results.reader import RunFile


def _macro_steps(run: RunFile) -> int:
    if run.samples < 2 or not run.step_s > 0:
        return 0
    time = run.time
    return round((time[-1] - time[0]) / run.step_s)


def _vehicle_peaks(vehicle: dict) -> dict:
    """Per-vehicle peaks: car-body |a| [m/s²] with its signed value, max Q/P and ΔP/P [-],
    with point or wheel and time."""

    def pick(section: str, value: str, where: str) -> dict | None:
        entry = vehicle.get(section)
        if not entry or entry.get(value) is None:
            return None
        out = {"max": entry[value], where: entry[where], "time_s": entry["time_s"]}
        if "value" in entry:  # a car-body peak: the signed acceleration at that sample
            out["value"] = entry["value"]
        return out

    return {
        "on_bridge_s": vehicle.get("on_bridge_s"),
        "carbody_vertical": pick("carbody_vertical", "abs", "point"),
        "carbody_lateral": pick("carbody_lateral", "abs", "point"),
        "derailment": pick("derailment", "max", "wheel"),
        "offload": pick("offload", "max", "wheel"),
    }


def run_summary(run: RunFile) -> dict:
    """Summary of a run: its stored metrics, or metrics computed from the signals when none
    are stored or the stored ones are of another ``metrics_version`` (``metrics`` says
    which).

    Keys: ``file``, ``status``, ``error``, ``record_label``, ``case``, ``solver``,
    ``earthquake_start_s``, ``step_s``, ``samples``, ``end_s`` (the last instant, τ [s]),
    ``qp_ceiling`` (the friction ceiling of Q/P without a flange, :func:`_qp_ceiling`),
    ``macro_steps``, ``wall_time_s``,
    ``bridge`` (vertical/radial peaks [m] with times [s] and spectral peaks [Hz]),
    ``carbody_vertical``/``carbody_lateral`` (peak [m/s²], vehicle, point, time),
    ``derailment``/``offload`` (max [-], vehicle, wheel, time), ``wheelset_lateral`` (the
    largest change of a wheelset's lateral position relative to the rails [m], vehicle,
    wheelset, time; its largest |value| and the start values), ``vehicles`` (the same peaks
    per vehicle), ``contact`` (loss events),
    ``coupling`` (mean and max iterations), ``metrics`` (``"stored"`` or how they were
    computed), ``inputs`` (the input files the run recorded, :func:`_inputs`).
    """
    metrics = run.metrics()
    metrics_source = "stored"
    if metrics is None:
        metrics, metrics_source = run_metrics(run), "computed from the signals"
    elif (stored := metrics.get("metrics_version")) != METRICS_VERSION:
        # another version's definitions (fields missing or meaning otherwise): this one's
        metrics = run_metrics(run)
        metrics_source = (f"computed from the signals (the stored ones are of metrics version "
                          f"{stored if stored is not None else 'unknown'}, this is "
                          f"{METRICS_VERSION})")
    train = metrics.get("train", {})
    return {
        "file": str(run.path),
        "status": run.status,
        "error": run.attr("error"),
        "record_label": run.record_label,
        "case": run.case,
        "solver": run.attr("solver"),
        "earthquake_start_s": run.earthquake_start_s,
        "step_s": run.step_s,
        "samples": run.samples,
        "end_s": run_end_s(run),
        "qp_ceiling": _qp_ceiling(run),
        "inputs": _inputs(run),
        "macro_steps": _macro_steps(run),
        "wall_time_s": run.attr("wall_time_s"),
        "metrics": metrics_source,
        "bridge": metrics.get("bridge"),
        "carbody_vertical": train.get("carbody_vertical"),
        "carbody_lateral": train.get("carbody_lateral"),
        "derailment": train.get("derailment"),
        "offload": train.get("offload"),
        "wheelset_lateral": train.get("wheelset_lateral"),
        "vehicles": {g: _vehicle_peaks(v) for g, v in metrics.get("vehicles", {}).items()},
        "contact": metrics.get("contact") if metrics.get("vehicles") else None,
        "coupling": metrics.get("coupling"),
    }


def _qp_ceiling(run: RunFile) -> float | None:
    """The largest Q/P creep forces can give on a flangeless cone, (μ + tan δ)/(1 − μ·tan δ)
    with the scenario's friction μ and conicity tan δ (docs/vehicle.md), or None when the
    run file's scenario does not give them (a vehicle FMU of its own may differ). A rolled
    wheelset tilts its normal forces further, tan δ = λ + (1 + λ²)·φ, so that a wheelset far
    off its curving position can pass it."""
    data = run.scenario()
    try:
        mu, cone = float(data["train"]["friction"]), float(data["track"]["conicity"])
    except (KeyError, TypeError, ValueError):
        return None
    if data["train"].get("vehicle_fmu") or not 1.0 - mu * cone > 0:
        return None
    return (mu + cone) / (1.0 - mu * cone)


def _num(value: object, fmt: str = ".4g", unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    text = format(value, fmt) if isinstance(value, int | float) else str(value)
    return f"{text} {unit}".rstrip()


def _length(metres: float) -> str:
    """A length [m] in mm below 1 m, else in m."""
    return f"{metres * 1e3:.3g} mm" if abs(metres) < 0.9995 else f"{metres:.3g} m"


def _limit_note(entry: dict, limit_key: str) -> str:
    return f"limit {entry[limit_key]:g}, {'EXCEEDED' if entry['exceeded'] else 'not exceeded'}"


def summary_rows(summary: dict) -> list[tuple[str, str]]:
    """The summary as (label, value) rows, for text output and the HTML report."""
    rows = [
        ("status", summary["status"] + (f" ({summary['error']})" if summary["error"] else "")),
        ("record", summary["record_label"] or "–"),
        ("case", summary["case"] or "–"),
        ("solver", str(summary["solver"])),
        ("earthquake start", _num(summary["earthquake_start_s"], ".3g", "s")),
    ]
    if summary.get("metrics", "stored") != "stored":
        rows.append(("metrics", summary["metrics"]))
    bridge = summary["bridge"] or {}
    # the spectral peak only under an earthquake, as fig. 4 draws spectra: without one the
    # deck deflects quasi-statically and the peak is the first bin above the search limit
    quake = has_earthquake(summary.get("case"), summary.get("earthquake_start_s"),
                           summary.get("end_s"))
    for direction in ("vertical", "radial"):
        entry = bridge.get(direction)
        if entry:
            signed = entry.get("value_m", entry["peak_m"])
            spectral = (
                _num(entry["spectral_peak_hz"], ".3g", "Hz") if quake else "– (no earthquake)"
            )
            rows.append(
                (
                    f"bridge midpoint {direction} peak",
                    f"{_num(signed, '+.4g', 'm')} at τ = {_num(entry['time_s'], '.3f', 's')}"
                    f" (mean {_num(entry.get('mean_m'), '+.3g', 'm')})"
                    f"; spectral peak {spectral}",
                )
            )
    for key, name in (("carbody_vertical", "vertical"), ("carbody_lateral", "lateral")):
        entry = summary[key]
        if entry:
            rows.append(
                (
                    f"car-body {name} acceleration peak",
                    f"{entry.get('value', entry['abs']):+.3g} m/s² ({entry['vehicle']}, "
                    f"{entry['point']}, τ = {entry['time_s']:.3f} s; "
                    f"|a| {_limit_note(entry, 'limit_mps2')})",
                )
            )
    contact = summary["contact"]
    first_loss = (contact["first_events"][0] if contact is not None and contact["first_events"]
                  else None)
    for key, name in (("derailment", "max Q/P"), ("offload", "max ΔP/P")):
        entry = summary[key]
        if entry:
            notes = [_limit_note(entry, "limit")]
            if key == "derailment" and entry["max"] == 0.0:
                # a vehicle without lateral dynamics (the vertical-plane FMU): not a pass
                notes = ["no lateral wheel force in the whole run (a vehicle model without "
                         "lateral dynamics), so this is no derailment assessment"]
            ceiling = summary.get("qp_ceiling")
            if key == "derailment" and ceiling is not None:
                # without a flange the lateral force is creep-limited (NOTES.md, Q/P)
                notes.append(
                    f"the flangeless model caps Q/P at {ceiling:.3g} by friction (more as "
                    "a wheelset's roll tilts its contact)"
                    + (": reached, so this is no derailment assessment"
                       if entry["max"] >= 0.99 * ceiling else ""))
            if first_loss is not None and entry["time_s"] > first_loss["start_s"]:
                notes.append(f"after the first contact loss at τ = {first_loss['start_s']:.3f} "
                             "s, where rigid contact no longer holds")
            rows.append(
                (
                    name,
                    f"{entry['max']:.3g} ({entry['vehicle']}, wheel {entry['wheel']}, "
                    f"τ = {entry['time_s']:.3f} s; {'; '.join(notes)})",
                )
            )
    lateral = summary.get("wheelset_lateral")
    if lateral:
        limits, firsts = lateral.get("change_limits_m"), lateral.get("first_change")
        passings = ""
        if limits and firsts and len(limits) == len(firsts):  # not in files of older code
            passings = "; first by more than " + ", ".join(
                f"{_length(limit)} at τ = {first['time_s']:.3f} s ({first['vehicle']})"
                if first else f"{_length(limit)} never"
                for limit, first in zip(limits, firsts, strict=True))
        rows.append(
            (
                "wheelset lateral position",
                f"moves up to {_length(lateral['max_change_m'])} from its start "
                f"({lateral['vehicle']}, wheelset {lateral['change_wheelset']}, "
                f"τ = {lateral['change_time_s']:.3f} s){passings}; no flange in the model (a "
                "real wheel touches the rail after 3–9 mm)",
            )
        )
    for group, peaks in summary.get("vehicles", {}).items():
        values = []
        for key, label, unit in (
            ("carbody_vertical", "az", "m/s²"),
            ("carbody_lateral", "ay", "m/s²"),
            ("derailment", "Q/P", ""),
            ("offload", "ΔP/P", ""),
        ):
            peak = peaks[key]
            if peak is None:
                number = None
            else:
                number = peak.get("value", peak["max"]) if unit else peak["max"]
            values.append(f"{label} {_num(number, '+.3g' if unit else '.3g', unit)}")
        rows.append((f"{group} peaks", ", ".join(values)))
    if contact is not None:
        first = first_loss
        text = f"{contact['events']} event(s), {contact['loss_samples']} wheel-sample(s)"
        if first:
            text += (
                f"; first {first['vehicle']} wheel {first['wheel']} "
                f"at τ = {first['start_s']:.3f}–{first['end_s']:.3f} s"
            )
        rows.append(("contact loss", text))
    for entry in summary.get("inputs") or ():
        rows.append((f"input {entry['key']}",
                     f"{entry['path']} (SHA-256 {entry['sha256'][:12]}…"
                     + (f"; {entry['change']})" if entry["change"] else ", unchanged)")))
    rows.append(("wall time", _num(summary["wall_time_s"], ".3g", "s")))
    rows.append(("macro steps", f"{summary['macro_steps']} (step {summary['step_s']:g} s)"))
    coupling = summary["coupling"]
    if coupling:
        rows.append(
            (
                "coupling iterations",
                f"mean {coupling['mean_iterations']:.3g}, max {coupling['max_iterations']}",
            )
        )
    return rows


def _inputs(run: RunFile) -> list[dict] | None:
    """The input files the run recorded (:mod:`cosim.input_record`): per file its scenario
    key, path, SHA-256 and how it differs now (``None``: it holds the same bytes); ``None``
    for a run file written before runs recorded them."""
    from cosim import input_record

    stored = run.attr(input_record.ATTRIBUTE)
    if stored is None:
        return None
    try:
        items = input_record.recorded_inputs(stored)
    except ValueError:
        return None
    return [{"key": key, "path": path, "sha256": digest,
             "change": input_record.file_change(path, digest)} for key, path, digest in items]


def format_summary(summary: dict) -> str:
    """The summary as aligned text lines."""
    rows = summary_rows(summary)
    width = max(len(label) for label, _ in rows)
    lines = [summary["file"]]
    lines += [f"  {label:<{width}}  {value}" for label, value in rows]
    return "\n".join(lines)


_PEAK_KEYS = ("bridge", "carbody_vertical", "carbody_lateral", "derailment", "offload",
              "wheelset_lateral", "contact", "coupling", "wall_time_s", "macro_steps", "status",
              "record_label")


def summary_metrics(path: str | Path) -> dict:
    """The peak metrics of a run file, for tables of many runs (a sweep's summary).

    The entries of :func:`run_summary` that describe the response (bridge, car-body
    accelerations, safety factors, contact, coupling effort, wall time, status and record),
    without the per-vehicle breakdown.
    """
    with RunFile(path) as run:
        summary = run_summary(run)
    return {key: summary[key] for key in _PEAK_KEYS if key in summary}
