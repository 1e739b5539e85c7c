"""The HTML report of one or more runs: the figures and a summary table, one self-contained
page (no external assets; the PNGs sit beside it)."""

from __future__ import annotations

import html
from pathlib import Path

from cosim.results.figures import figure_captions, plot_runs
from cosim.results.labels import legend_labels, record_caption
from cosim.results.reader import RunFile
from cosim.results.summary import run_summary, summary_rows

REPORT_FILE = "report.html"

_STYLE = """
body { font-family: sans-serif; margin: 2em; max-width: 80em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.3em 0.6em; text-align: left; vertical-align: top; }
th { background: #eee; }
figure { margin: 2em 0; }
img { max-width: 100%; border: 1px solid #ddd; }
.synthetic { color: #a00; font-weight: bold; }
"""


def _table(runs: list[RunFile], summaries: list[dict]) -> str:
    labels = legend_labels(runs)
    columns = [dict(summary_rows(s)) for s in summaries]
    names: list[str] = []
    for rows in columns:
        names += [n for n in rows if n not in names]
    head = "".join(
        f"<th>{html.escape(label)}<br><small>{html.escape(run.path.name)}</small></th>"
        for label, run in zip(labels, runs, strict=True)
    )
    body = []
    for name in names:
        cells = "".join(f"<td>{html.escape(rows.get(name, '–'))}</td>" for rows in columns)
        body.append(f"<tr><th>{html.escape(name)}</th>{cells}</tr>")
    return f"<table><tr><th>quantity</th>{head}</tr>{''.join(body)}</table>"


def write_report(paths: list[str | Path], out_dir: str | Path) -> Path:
    """Write the figures and ``report.html`` for the run files ``paths`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = [RunFile(p) for p in paths]
    try:
        figures = plot_runs(runs, out)
        summaries = [run_summary(r) for r in runs]
        captions = figure_captions(runs)  # what the figures drew (window, vehicles)
        record = record_caption(runs)  # runs without earthquake left out
        synthetic = any(r.attr("record_synthetic", False) for r in runs)
        notes = []
        if synthetic:
            notes.append(
                '<p class="synthetic">The ground motion is SYNTHETIC (generated), not a '
                "recorded earthquake.</p>"
            )
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8"><title>cosim report</title>',
            f"<style>{_STYLE}</style></head><body>",
            "<h1>Seismic train–bridge runs</h1>",
            f"<p>{html.escape(record)}</p>",
            *notes,
            "<h2>Summary</h2>",
            _table(runs, summaries),
            "<h2>Figures</h2>",
        ]
        for key, path in figures.items():
            caption = html.escape(captions[key])
            parts.append(
                f'<figure><img src="{html.escape(path.name)}" alt="{caption}">'
                f"<figcaption>{html.escape(path.name)}: {caption}</figcaption></figure>"
            )
        parts.append("</body></html>")
    finally:
        for run in runs:
            run.close()
    report = out / REPORT_FILE
    report.write_text("\n".join(parts), encoding="utf-8")
    return report
