"""`cosim batch` end to end on a one-worker local cluster: exit status and printed summary."""

from __future__ import annotations

import csv

from cosim.cli import main
from cosim.paths import REPO_ROOT

PAPER = REPO_ROOT / "examples" / "paper.toml"


def test_batch_command_runs_the_sweep_and_reports_the_failed_case(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text(f'[sweep]\nname = "cli"\nbase = "{PAPER}"\n'
                    'runner = "cosim.batch.testing:passage_runner"\n'
                    'metrics = "cosim.batch.testing:read_metrics_file"\n'
                    '[parameters]\n"train.speed_kmh" = [100, 0, 200]\n')
    out = tmp_path / "out"
    assert main(["batch", str(path), "--workers", "1", "--out", str(out), "--no-progress"]) == 1
    captured = capsys.readouterr()
    assert "2 completed (0 already done), 1 failed, 3 cases" in captured.out
    assert "train.speed_kmh: must be positive, got 0.0" in captured.err
    with (out / "summary.csv").open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [r["status"] for r in rows] == ["completed", "failed", "completed"]
    # (207 + 20.5) m at 200 km/h
    assert float(rows[2]["first_vehicle_on_bridge_s [s]"]) == (207.0 + 20.5) / (200 / 3.6)
    # again, with the progress bar: it starts at the two cases done and counts the third
    assert main(["batch", str(path), "--workers", "1", "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "2 completed (2 already done), 1 failed" in captured.out
    assert "cli:  67%" in captured.err and "3/3" in captured.err
