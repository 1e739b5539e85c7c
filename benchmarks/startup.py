"""Start-up time of the ``cosim`` command line: wall time of short commands.

Each command runs in a fresh interpreter, alternately for the working tree and (with
``--baseline REV``) for the ``cosim`` package of git revision REV, ``--repeat`` times; the
median wall times and their ratios are printed. ``python -c pass`` is the floor no command
can go below. The run file that ``cosim summary`` reads is written once, by the working
tree, with the monolithic solver over 0.05 s of ``examples/quick.toml``.

    .venv/bin/python benchmarks/startup.py --baseline HEAD~1 --repeat 5
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _wall(cmd: list[str], tree: Path) -> float:
    """Wall time [s] of ``cmd`` with ``tree`` first on the module path."""
    begin = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)}, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - begin


def _baseline_tree(rev: str, folder: Path) -> Path:
    """The ``cosim`` package of revision ``rev`` extracted into ``folder``."""
    archive = subprocess.run(["git", "archive", rev, "cosim"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", metavar="REV", help="git revision to compare with")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each command (5)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_file = Path(tmp) / "quick.h5"
        subprocess.run([sys.executable, "-m", "cosim", "run", "examples/quick.toml",
                        "--solver", "monolithic", "--set", "solver.duration_s=0.05",
                        "-o", str(run_file)], cwd=ROOT, check=True,
                       stdout=subprocess.DEVNULL)
        trees = {"working tree": ROOT}
        if args.baseline:
            trees[args.baseline] = _baseline_tree(args.baseline, Path(tmp))
        commands = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "cosim --help": [sys.executable, "-m", "cosim", "--help"],
            "cosim run --help": [sys.executable, "-m", "cosim", "run", "--help"],
            "cosim summary RUN.h5": [sys.executable, "-m", "cosim", "summary", str(run_file)],
            "import cosim.study.run": [sys.executable, "-c", "import cosim.study.run"],
        }
        walls: dict[tuple[str, str], list[float]] = {}
        for _ in range(args.repeat):
            for name, cmd in commands.items():
                for label, tree in trees.items():
                    walls.setdefault((name, label), []).append(_wall(cmd, tree))
    labels = list(trees)
    print(f"median wall time [s] of {args.repeat} runs each, alternating")
    header = f"{'command':26}" + "".join(f"{label:>16}" for label in labels)
    if args.baseline:
        header += f"{'baseline / tree':>18}"
    print(header)
    for name in commands:
        medians = [statistics.median(walls[(name, label)]) for label in labels]
        line = f"{name:26}" + "".join(f"{m:16.3f}" for m in medians)
        if args.baseline:
            line += f"{medians[1] / medians[0]:18.2f}"
        print(line)


if __name__ == "__main__":
    main()
