"""Labels of runs and cases for figures, tables and summaries."""

from __future__ import annotations

from pathlib import Path

from cosim.results.reader import RunFile

CASE_LABELS = {
    "train-only": "(i) train, no earthquake",
    "ec8-mass": "(ii) bridge + 0.3·Qk mass",
    "coupled": "(iii) train + bridge",
}
"""The paper's three analysis cases."""


def case_label(case: str) -> str:
    """Readable label of an analysis case (the case name itself when unknown)."""
    return CASE_LABELS.get(case, case or "run")


def start_label(start_s: float) -> str:
    """The earthquake start [s] as it appears in a timing run's file name and in its legend:
    two decimals when they give ``start_s`` exactly (``0.54``, ``3.00``), else the shortest
    text that reads back as ``start_s`` (``0.541``, ``1e-05``). Distinct starts get distinct
    labels."""
    start = float(start_s)
    fixed = f"{start:.2f}"
    return fixed if float(fixed) == start and fixed != "-0.00" else repr(start)


def earthquake_label(start_s: float | None, end_s: float | None = None) -> str:
    """``"earthquake at τ = 3.11 s"`` (``0.541 s``: distinct starts, distinct labels),
    ``"no earthquake"``, or, for a start at or after the run's last instant ``end_s`` [s],
    ``"earthquake at τ = 5.67 s, after the run"``."""
    if start_s is None:
        return "no earthquake"
    after = "" if end_s is None or start_s < end_s else ", after the run"
    return f"earthquake at τ = {start_label(start_s)} s{after}"


def run_end_s(run: RunFile) -> float | None:
    """The run's last recorded instant on the analysis clock τ [s] (None without samples)."""
    time = run.time
    return float(time[-1]) if len(time) else None


def run_label(run: RunFile, with_start: bool = False, with_case: bool = True) -> str:
    """Label of one run in a legend: its case, and its earthquake start when asked."""
    parts = [case_label(run.case)] if with_case else []
    if with_start and run.earthquake_start_s is not None and run.case != "train-only":
        parts.append(earthquake_label(run.earthquake_start_s, run_end_s(run)))
    return ", ".join(parts) or case_label(run.case)


def _distinct_names(paths: list[Path]) -> list[str]:
    """The shortest path tails that tell the files apart: the stems (``coupled``), else
    with as many parent folders as needed (``study-a/runs/coupled``)."""
    resolved = [p.resolve() for p in paths]
    depth = max((len(p.parts) for p in resolved), default=1)
    for d in range(1, depth + 1):
        names = ["/".join((*p.parts[-d:-1], p.stem)) for p in resolved]
        if len(set(names)) == len(set(resolved)):
            return names
    return [str(p) for p in paths]


def legend_labels(runs: list[RunFile]) -> list[str]:
    """Distinct, short legend labels: the case, the start time only where needed, the file
    name where runs would still share a label (two runs of one case and start), and the
    status of a run that did not complete (``[failed at τ = 5.17 s]``)."""
    cases = {r.case for r in runs}
    several_per_case = len(cases) < len(runs)
    labels = [
        run_label(r, with_start=several_per_case, with_case=len(cases) > 1 or not several_per_case)
        for r in runs
    ]
    shared = {label for label in labels if labels.count(label) > 1}
    names = _distinct_names([r.path for r in runs])
    out = []
    for run, name, label in zip(runs, names, labels, strict=True):
        if label in shared:
            label = f"{label} ({name})"
        if run.status != "completed":
            end = run_end_s(run)
            label += (f" [{run.status}" + (f" at τ = {end:.2f} s]" if end is not None
                                           else ", no samples]"))
        out.append(label)
    return out


def has_earthquake(case: str | None, earthquake_start_s: float | None,
                   end_s: float | None = None) -> bool:
    """True for a run under an earthquake: not case (i), with a start time before the run's
    last instant ``end_s`` (τ [s]; not checked when None). The rule by which fig. 4 draws a
    run's spectra and the summary gives its spectral peaks: a run cut before its earthquake
    began (``solver.duration_s``) is a run without one."""
    return (case != "train-only" and earthquake_start_s is not None
            and (end_s is None or earthquake_start_s < end_s))


NO_RECORD_LABEL = "none"
"""``record_label`` of a run without earthquake."""


def record_caption(runs: list[RunFile]) -> str:
    """``"Record: ..."`` naming the distinct record labels of the runs with an earthquake
    (synthetic marked); runs without one (label ``none``) are left out."""
    quaking = [r for r in runs if has_earthquake(r.case, r.earthquake_start_s, run_end_s(r))]
    labels = []
    for run in quaking:
        label = run.record_label
        if label and label != NO_RECORD_LABEL and label not in labels:
            labels.append(label)
    if labels:
        return "Record: " + "; ".join(labels)
    if runs and not quaking:
        return "Record: none (no earthquake)"
    return "Record: not recorded"
