"""The command line in a terminal whose encoding cannot show its characters ("–", "Δ", "²",
"·"): output is printed with "?" in their place instead of failing with
UnicodeEncodeError. Each command runs in a fresh interpreter whose standard streams are
ASCII (``PYTHONIOENCODING=ascii``, as a Latin-1 or ASCII locale gives)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.results.synthetic import SyntheticRun, write_synthetic_run


def _cosim(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONIOENCODING": "ascii", "PYTHONUTF8": "0"}
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True,
                          env=env, timeout=120)


@pytest.mark.parametrize("command", ["run", "record", "study", "plot", "simulate"])
def test_help_prints_in_an_ascii_terminal(command: str) -> None:
    done = _cosim(command, "--help")
    assert done.returncode == 0, done.stderr.decode(errors="replace")[-2000:]
    assert done.stdout.decode("ascii").startswith(f"usage: cosim {command}")


def test_summary_prints_in_an_ascii_terminal(tmp_path: Path) -> None:
    run = write_synthetic_run(tmp_path / "run.h5", SyntheticRun(
        case="coupled", n_vehicles=2, duration_s=2.0, step_s=0.01))
    done = _cosim("summary", str(run))
    assert done.returncode == 0, done.stderr.decode(errors="replace")[-2000:]
    text = done.stdout.decode("ascii")
    assert "?P/P" in text  # ΔP/P, its Δ replaced
