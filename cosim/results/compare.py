"""Comparing two runs signal by signal (``cosim compare``).

For every time series present in both files, with the first file as the reference:
the largest absolute difference over all samples and columns, that difference divided by
the reference's peak |x|, and the time (and column) of the largest difference. When one
run's grid is the start of the other's (a run that stopped early: failed, or still
running), the samples both hold are compared; when the grids differ otherwise, the second
run is interpolated linearly onto the reference grid over the interval both cover. The
result says which, and gives both runs' status: a run that did not complete is compared
only as far as it went.
"""

from __future__ import annotations

import numpy as np

from cosim.results.reader import RunFile


def same_grid(time_a: np.ndarray, time_b: np.ndarray) -> bool:
    """True when two time grids hold the same instants (to 1e-9 of the step)."""
    if time_a.shape != time_b.shape:
        return False
    if time_a.size < 2:
        return bool(np.array_equal(time_a, time_b))
    tol = 1e-9 * float(np.min(np.abs(np.diff(time_a))))
    return bool(np.allclose(time_a, time_b, rtol=0.0, atol=tol))


def _on_grid(time: np.ndarray, time_src: np.ndarray, values: np.ndarray) -> np.ndarray:
    table = values.reshape(values.shape[0], -1).astype(float)
    out = np.column_stack([np.interp(time, time_src, column) for column in table.T])
    return out.reshape((time.size, *values.shape[1:]))


def signal_difference(time: np.ndarray, reference: np.ndarray, other: np.ndarray) -> dict:
    """Largest |other − reference|, relative to the reference peak, and where it is.

    Parameters
    ----------
    time
        Common grid [s], shape (n,).
    reference, other
        Histories on ``time``, shape (n,) or (n, k).

    Samples that are finite in one run and not in the other (a run that turned NaN part-way)
    are a difference without bound: ``max_abs_diff`` and ``relative_to_peak`` are inf at the
    first of them, and ``one_sided`` counts them. Samples not finite in both runs are left
    out; a signal that one run or both have no finite sample of (the car-body accelerations
    of a vehicle FMU that has none) gives ``None`` for every value.
    """
    ref = reference.reshape(reference.shape[0], -1).astype(float)
    oth = other.reshape(ref.shape).astype(float)
    one_sided = np.isfinite(ref) != np.isfinite(oth)
    if not np.isfinite(ref).any() or not np.isfinite(oth).any():
        one_sided[:] = False  # a signal one run does not have (NaN throughout)
    diff = np.abs(oth - ref)
    if not one_sided.any() and not np.isfinite(diff).any():
        return {"max_abs_diff": None, "reference_peak": None, "relative_to_peak": None,
                "time_s": None, "column": None, "one_sided": 0}
    peak = float(np.nanmax(np.abs(np.where(np.isfinite(ref), ref, np.nan)))) \
        if np.isfinite(ref).any() else float("nan")
    if one_sided.any():
        index, column = np.unravel_index(int(np.argmax(one_sided)), one_sided.shape)
        max_abs = relative = float("inf")
    else:
        index, column = np.unravel_index(int(np.nanargmax(diff)), diff.shape)
        max_abs = float(diff[index, column])
        relative = max_abs / peak if peak > 0 else (0.0 if max_abs == 0 else None)
    return {
        "max_abs_diff": max_abs,
        "reference_peak": peak,
        "relative_to_peak": relative,
        "time_s": float(time[index]),  # column below is 0-based
        "column": int(column) if reference.ndim > 1 else None,
        "one_sided": int(one_sided.sum()),
    }


def compare_runs(reference: RunFile, other: RunFile) -> dict:
    """Differences of every shared time series of two runs (see the module docstring).

    Returns
    -------
    dict
        ``reference``, ``other`` (paths), ``interpolated`` (bool), ``grid`` (samples and
        interval compared), ``signals`` ({key: difference, with ``unit``}), ``only_in_reference``
        and ``only_in_other`` (keys), ``shape_mismatch`` (keys with different column counts).
    """
    time_a, time_b = reference.time, other.time
    n = min(time_a.size, time_b.size)
    interpolated = not same_grid(time_a[:n], time_b[:n])
    if interpolated:
        inside = (time_a >= time_b[0] - 1e-12) & (time_a <= time_b[-1] + 1e-12)
        grid = time_a[inside]
    else:  # the same grid, or one the start of the other: the samples both hold
        inside = np.arange(time_a.size) < n
        grid = time_a[:n]
    keys_a, keys_b = set(reference.signal_keys()), set(other.signal_keys())
    signals, mismatched = {}, []
    for key in sorted(keys_a & keys_b):
        a, b = reference.signal(key), other.signal(key)
        if a.shape[1:] != b.shape[1:]:
            mismatched.append(key)
            continue
        if grid.size == 0:
            continue
        b_on_grid = _on_grid(grid, time_b, b) if interpolated else b[:n]
        entry = signal_difference(grid, a[inside], b_on_grid)
        entry["unit"] = reference.unit(key)
        signals[key] = entry
    return {
        "reference": str(reference.path),
        "other": str(other.path),
        "status": {"reference": reference.status, "other": other.status},
        "samples": {"reference": int(time_a.size), "other": int(time_b.size)},
        "interpolated": interpolated,
        "grid": {
            "samples": int(grid.size),
            "start_s": float(grid[0]) if grid.size else None,
            "end_s": float(grid[-1]) if grid.size else None,
        },
        "signals": signals,
        "only_in_reference": sorted(keys_a - keys_b),
        "only_in_other": sorted(keys_b - keys_a),
        "shape_mismatch": mismatched,
    }


def format_comparison(result: dict) -> str:
    """The comparison as a text table."""
    status, samples = result["status"], result["samples"]
    lines = [f"reference: {result['reference']} ({status['reference']})",
             f"other:     {result['other']} ({status['other']})"]
    for which in ("reference", "other"):
        if status[which] != "completed":
            lines.append(f"warning: the {which} run is {status[which]!r}, not completed: it "
                         "is compared only as far as it went")
    grid = result["grid"]
    if result["interpolated"]:
        lines.append(
            f"time grids differ: the other run is interpolated linearly onto the reference "
            f"grid over {grid['start_s']:.6g}–{grid['end_s']:.6g} s ({grid['samples']} samples)"
        )
    elif samples["reference"] != samples["other"]:
        shorter = "other" if samples["other"] < samples["reference"] else "reference"
        end = "–" if grid["end_s"] is None else f"{grid['end_s']:.6g} s"
        lines.append(f"same time grid; the {shorter} run ends at {end}: the {grid['samples']} "
                     f"samples both hold are compared (reference {samples['reference']}, "
                     f"other {samples['other']})")
    else:
        lines.append(f"same time grid ({grid['samples']} samples)")
    lines.append(
        f"{'signal [column]':<28} {'max |diff|':>12} {'unit':<6} {'rel. peak':>10} {'at τ [s]':>10}"
    )
    for key, entry in result["signals"].items():
        rel = entry["relative_to_peak"]
        rel_text = "–" if rel is None else f"{rel:.3e}"
        column = f" [{entry['column']}]" if entry["column"] is not None else ""
        if entry["max_abs_diff"] is None:
            lines.append(f"{key:<28} {'–':>12} {entry['unit']:<6} {'–':>10} {'–':>10}"
                         "  (no finite values to compare)")
            continue
        one_sided = entry.get("one_sided", 0)
        lines.append(
            f"{key + column:<28} {entry['max_abs_diff']:>12.4e} {entry['unit']:<6} "
            f"{rel_text:>10} {entry['time_s']:>10.4f}"
            + (f"  ({one_sided} samples finite in one run only, the first at this time)"
               if one_sided else "")
        )
    extra = (("only in reference", "only_in_reference"), ("only in other", "only_in_other"))
    for label, key in extra:
        if result[key]:
            lines.append(f"{label}: {', '.join(result[key])}")
    if result["shape_mismatch"]:
        lines.append(f"different column counts: {', '.join(result['shape_mismatch'])}")
    return "\n".join(lines)
