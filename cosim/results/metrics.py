"""Metrics of a seismic train–bridge run: bridge peaks and spectra, ride comfort, running
safety, the rigid-contact check and coupling effort.

Definitions (``../shared/reference/README.md`` §4, Zeng & Dimitrakopoulos):

- peak of a history: the largest absolute value, reported with its signed value and time;
- car-body accelerations [m/s²] against the ride-comfort limits 2.0 (vertical) and 1.5
  (lateral/radial), over the samples while the vehicle is on the bridge (any wheel on it);
- derailment factor Q/P = |Q|/P [-] of each wheel (lateral over vertical wheel force) against
  0.8, undefined (left out) where P ≤ 0;
- offload factor ΔP/P_static = (P_static − P)/P_static [-], positive when the wheel unloads,
  against 0.6;
- both factors only over the samples while that wheel is on the bridge;
- rigid-contact check: every sample with P < 0 or the contact flag false is a loss of
  contact; runs of consecutive samples of one wheel are reported as events;
- wheelset lateral position dy [m] relative to the rails (the flangeless model's check):
  the largest |dy| and the largest change from the first sample (the running position on
  the approach, before any earthquake), over all samples; the model has no flange, a real
  wheel touches the rail with its flange after a clearance of about 3–9 mm a side.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from cosim.results import layout
from cosim.results.errors import RunFileError
from cosim.results.reader import RunFile
from cosim.results.spectra import amplitude_spectrum, uniform_step

METRICS_VERSION = 3

VERTICAL_COMFORT_LIMIT_MPS2 = 2.0
"""Car-body vertical acceleration limit [m/s²] (paper; China Ministry of Railways 1986)."""

LATERAL_COMFORT_LIMIT_MPS2 = 1.5
"""Car-body lateral (radial) acceleration limit [m/s²] (same source)."""

DERAILMENT_LIMIT = 0.8
"""Derailment factor Q/P threshold [-]."""

OFFLOAD_LIMIT = 0.6
"""Offload factor ΔP/P_static threshold [-]."""

MAX_EVENTS = 50
"""Contact-loss events listed in the metrics (all are counted)."""

LATERAL_CHANGES_M = (0.01, 0.05)
"""Changes of a wheelset's lateral position from the start [m] whose first passing is
reported (``wheelset_lateral``)."""


@dataclass(frozen=True)
class Peak:
    """Peak of |x| over the selected samples.

    Attributes
    ----------
    abs
        Largest absolute value.
    value
        Signed value there.
    time_s
        Its time [s].
    index
        Its sample index.
    column
        Its column (0-based) for a history of shape (n, k), else 0.
    """

    abs: float
    value: float
    time_s: float
    index: int
    column: int = 0

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def peak_abs(time_s: np.ndarray, x: np.ndarray, mask: np.ndarray | None = None) -> Peak | None:
    """Peak of |x| over the samples where ``mask`` (n,) is true (all by default).

    ``x`` has shape (n,) or (n, k); NaN samples are ignored. Returns ``None`` when no sample
    is selected.
    """
    values = np.asarray(x, dtype=float)
    if values.shape[0] == 0 or values.size == 0:  # no sample (a run killed before its first)
        return None
    table = values.reshape(values.shape[0], -1)
    keep = np.ones(table.shape[0], bool) if mask is None else np.asarray(mask, bool)
    magnitude = np.where(keep[:, None] & np.isfinite(table), np.abs(table), -np.inf)
    if not np.isfinite(magnitude).any():
        return None
    index, column = np.unravel_index(int(np.argmax(magnitude)), magnitude.shape)
    return Peak(
        abs=float(magnitude[index, column]),
        value=float(table[index, column]),
        time_s=float(time_s[index]),
        index=int(index),
        column=int(column),
    )


def derailment_factor(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Q/P = |Q|/P per sample and wheel [-], NaN where P ≤ 0; same shape as P."""
    P = np.asarray(P, dtype=float)
    Q = np.asarray(Q, dtype=float)
    out = np.full(P.shape, np.nan)
    np.divide(np.abs(Q), P, out=out, where=P > 0)
    return out


def offload_factor(P: np.ndarray, P_static: np.ndarray) -> np.ndarray:
    """ΔP/P_static = (P_static − P)/P_static per sample and wheel [-]; P (n, 8), P_static (8,)."""
    P_static = np.asarray(P_static, dtype=float)
    if np.any(P_static <= 0):
        raise ValueError("static wheel loads must be positive")
    return (P_static - np.asarray(P, dtype=float)) / P_static


def wheel_maxima(
    time_s: np.ndarray, factor: np.ndarray, on_bridge: np.ndarray, limit: float
) -> dict:
    """Largest value of a wheel factor (n, 8) per wheel, over the samples on the bridge.

    Returns
    -------
    dict
        ``per_wheel``: for wheels 1..8 ``{"max", "time_s"}`` (``None`` values for a wheel
        never on the bridge); ``max``, ``wheel`` (1-based), ``time_s`` of the largest; the
        ``limit`` and whether it is ``exceeded``.
    """
    per_wheel = []
    best: tuple[float, int, float] | None = None
    for k in range(factor.shape[1]):
        keep = on_bridge[:, k] & np.isfinite(factor[:, k])
        if not keep.any():
            per_wheel.append({"max": None, "time_s": None})
            continue
        i = np.flatnonzero(keep)[np.argmax(factor[keep, k])]
        value, when = float(factor[i, k]), float(time_s[i])
        per_wheel.append({"max": value, "time_s": when})
        if best is None or value > best[0]:
            best = (value, k + 1, when)
    result: dict = {"per_wheel": per_wheel, "limit": limit}
    if best is None:
        result.update(max=None, wheel=None, time_s=None, exceeded=False)
    else:
        result.update(max=best[0], wheel=best[1], time_s=best[2], exceeded=best[0] > limit)
    return result


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of each run of true values of a boolean vector."""
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def contact_losses(
    time_s: np.ndarray,
    P: np.ndarray,
    contact: np.ndarray | None,
    on_bridge: np.ndarray,
    vehicle: str,
) -> tuple[int, int, list[dict]]:
    """Rigid-contact check of one vehicle over all samples.

    Returns
    -------
    loss_samples, negative_P_samples, events
        Samples (summed over wheels) with a loss of contact, of them those with P < 0, and
        one event per run of consecutive loss samples of a wheel: ``vehicle``, ``wheel``
        (1-based), ``start_s``, ``end_s``, ``samples``, ``min_P_N``, ``on_bridge``; in order
        of start time (then wheel), so that the first ones kept are the earliest.
    """
    negative = np.asarray(P) < 0
    loss = negative if contact is None else negative | ~np.asarray(contact, bool)
    events = []
    for k in range(loss.shape[1]):
        for first, last in _runs(loss[:, k]):
            span = slice(first, last + 1)
            events.append(
                {
                    "vehicle": vehicle,
                    "wheel": k + 1,
                    "start_s": float(time_s[first]),
                    "end_s": float(time_s[last]),
                    "samples": last - first + 1,
                    "min_P_N": float(np.min(P[span, k])),
                    "on_bridge": bool(on_bridge[span, k].any()),
                }
            )
    events.sort(key=lambda e: (e["start_s"], e["wheel"]))
    return int(loss.sum()), int(negative.sum()), events


def wheelset_lateral(time_s: np.ndarray, dy: np.ndarray) -> dict | None:
    """The wheelsets' lateral positions dy (n, 4) [m] relative to the rails: ``start_m``
    (the first sample, per wheelset), the largest |dy| (``max_abs_m``, its signed
    ``value_m``, ``wheelset`` 1-based, ``time_s``), the largest change from the start
    (``max_change_m``, ``change_wheelset``, ``change_time_s``), and ``first_change_s``:
    for each of :data:`LATERAL_CHANGES_M` (``change_limits_m``) the first time [s] any
    wheelset's change exceeded it (``None``: never); ``None`` when no sample is finite (a
    vehicle that does not provide it)."""
    dy = np.asarray(dy, dtype=float)
    largest = peak_abs(time_s, dy)
    if largest is None:
        return None
    moved = np.abs(dy - dy[0])
    change = peak_abs(time_s, moved)
    reached = np.max(np.where(np.isfinite(moved), moved, -np.inf), axis=1)
    first = [float(time_s[np.argmax(reached > limit)]) if (reached > limit).any() else None
             for limit in LATERAL_CHANGES_M]
    return {"start_m": dy[0].tolist(), "max_abs_m": largest.abs, "value_m": largest.value,
            "wheelset": largest.column + 1, "time_s": largest.time_s,
            "max_change_m": None if change is None else change.abs,
            "change_wheelset": None if change is None else change.column + 1,
            "change_time_s": None if change is None else change.time_s,
            "change_limits_m": list(LATERAL_CHANGES_M), "first_change_s": first}


def _first_lateral_changes(vehicles: dict) -> list[dict | None]:
    """Train-wide, for each of :data:`LATERAL_CHANGES_M`, the earliest first passing:
    ``{"time_s", "vehicle"}`` or ``None``."""
    out: list[dict | None] = []
    for k in range(len(LATERAL_CHANGES_M)):
        best = None
        for group, metrics in vehicles.items():
            entry = metrics.get("wheelset_lateral")
            when = entry["first_change_s"][k] if entry else None
            if when is not None and (best is None or when < best["time_s"]):
                best = {"time_s": when, "vehicle": group}
        out.append(best)
    return out


def _with_limit(peak: Peak | None, limit: float) -> dict | None:
    if peak is None:
        return None
    out = peak.as_dict()
    out.update(
        point=layout.CARBODY_POINTS[peak.column], limit_mps2=limit, exceeded=peak.abs > limit
    )
    return out


def vehicle_metrics(run: RunFile, group: str) -> dict:
    """Comfort, safety and contact metrics of one vehicle group of a run."""
    time = run.time
    on_bridge = run.signal(f"{group}/on_bridge").astype(bool)
    vehicle_on = on_bridge.any(axis=1)
    out: dict = {"on_bridge_samples": int(vehicle_on.sum())}
    if vehicle_on.any():
        out["on_bridge_s"] = [float(time[vehicle_on][0]), float(time[vehicle_on][-1])]
    if run.has(f"{group}/carbody_az"):
        az = run.signal(f"{group}/carbody_az")
        out["carbody_vertical"] = _with_limit(
            peak_abs(time, az, vehicle_on), VERTICAL_COMFORT_LIMIT_MPS2
        )
    if run.has(f"{group}/carbody_ay"):
        ay = run.signal(f"{group}/carbody_ay")
        out["carbody_lateral"] = _with_limit(
            peak_abs(time, ay, vehicle_on), LATERAL_COMFORT_LIMIT_MPS2
        )
    P = run.signal(f"{group}/P")
    if run.has(f"{group}/Q"):
        qp = derailment_factor(P, run.signal(f"{group}/Q"))
        out["derailment"] = wheel_maxima(time, qp, on_bridge, DERAILMENT_LIMIT)
    p_static = static_loads(run, group)
    if p_static is not None:
        out["offload"] = wheel_maxima(time, offload_factor(P, p_static), on_bridge, OFFLOAD_LIMIT)
    if run.has(f"{group}/wheelset_dy"):
        out["wheelset_lateral"] = wheelset_lateral(time, run.signal(f"{group}/wheelset_dy"))
    contact = run.signal(f"{group}/contact") if run.has(f"{group}/contact") else None
    loss, negative, events = contact_losses(time, P, contact, on_bridge, group)
    out["contact"] = {
        "loss_samples": loss,
        "negative_P_samples": negative,
        "events": len(events),
        "first_events": events[:MAX_EVENTS],
    }
    return out


def static_loads(run: RunFile, group: str) -> np.ndarray | None:
    """Static wheel loads P_static (8,) [N] of a vehicle group, or ``None`` if not stored."""
    key = f"{group}/P_static"
    try:
        return np.asarray(run.constant(key), dtype=float)
    except RunFileError:
        return None


def bridge_metrics(run: RunFile) -> dict | None:
    """Peaks and spectral peaks of the deck-midpoint vertical and radial displacements."""
    names = {"vertical": "bridge/midpoint_uz", "radial": "bridge/midpoint_ur"}
    if not all(run.has(key) for key in names.values()) or run.samples < 2:
        return None
    time = run.time
    dt = uniform_step(time)
    out = {}
    for direction, key in names.items():
        history = run.signal(key)
        peak = peak_abs(time, history)
        if np.ptp(history) > 1e-12 * max(1.0, float(np.max(np.abs(history)))):
            frequency, amplitude = amplitude_spectrum(history, dt).peak()
        else:  # a constant history has no vibration to locate
            frequency, amplitude = float("nan"), 0.0
        out[direction] = {
            "peak_m": peak.abs if peak else None,
            "value_m": peak.value if peak else None,
            "time_s": peak.time_s if peak else None,
            "mean_m": float(np.mean(history)),
            "spectral_peak_hz": frequency,
            "spectral_peak_amplitude_m_s": amplitude,
        }
    return out


def coupling_metrics(run: RunFile) -> dict | None:
    """Mean and largest coupling iterations per macro step and the largest final residual.

    Sample k ≥ 1 holds the macro step that ends at t_k; sample 0 is the initial state, no
    macro step (its entries are 0), and is left out: the mean is over the n macro steps.
    ``None`` without coupling signals or without a macro step.
    """
    if not run.has("coupling/iterations"):
        return None
    iterations = run.signal("coupling/iterations")[1:]
    if iterations.size == 0:
        return None
    out = {"mean_iterations": float(np.mean(iterations)), "max_iterations": int(iterations.max())}
    if run.has("coupling/residual"):
        out["max_residual"] = float(np.nanmax(run.signal("coupling/residual")[1:]))
    return out


def _train_maximum(vehicles: dict, section: str, field: str) -> dict | None:
    best = None
    for group, metrics in vehicles.items():
        entry = metrics.get(section)
        if not entry or entry.get(field) is None:
            continue
        if best is None or entry[field] > best[field]:
            best = {"vehicle": group, **{k: v for k, v in entry.items() if k != "per_wheel"}}
    return best


def _train_lateral(vehicles: dict) -> dict | None:
    """The vehicle with the largest change of a wheelset's lateral position (its entry:
    largest change, largest |value| and start values of that vehicle), with the train's
    earliest first passings (``first_change``) instead of the vehicle's own."""
    best = _train_maximum(vehicles, "wheelset_lateral", "max_change_m")
    if best is not None:  # the train's first passings in place of that vehicle's own
        del best["first_change_s"]
        best["first_change"] = _first_lateral_changes(vehicles)
    return best


def run_metrics(run: RunFile) -> dict:
    """Every metric of a run, as a nested mapping of plain values (see the module docstring)."""
    vehicles = {group: vehicle_metrics(run, group) for group in run.vehicle_groups()}
    events = [e for v in vehicles.values() for e in v["contact"]["first_events"]]
    events.sort(key=lambda e: (e["start_s"], e["vehicle"], e["wheel"]))
    return {
        "metrics_version": METRICS_VERSION,
        "bridge": bridge_metrics(run),
        "vehicles": vehicles,
        "train": {
            "carbody_vertical": _train_maximum(vehicles, "carbody_vertical", "abs"),
            "carbody_lateral": _train_maximum(vehicles, "carbody_lateral", "abs"),
            "derailment": _train_maximum(vehicles, "derailment", "max"),
            "offload": _train_maximum(vehicles, "offload", "max"),
            "wheelset_lateral": _train_lateral(vehicles),
        },
        "contact": {
            "loss_samples": sum(v["contact"]["loss_samples"] for v in vehicles.values()),
            "negative_P_samples": sum(
                v["contact"]["negative_P_samples"] for v in vehicles.values()
            ),
            "events": sum(v["contact"]["events"] for v in vehicles.values()),
            "first_events": events[:MAX_EVENTS],
            "rigid_contact_holds": not events,
        },
        "coupling": coupling_metrics(run),
    }
