"""What the SIGKILL tests share: run a child that reports each step it has recorded, kill it,
and the step every report older than one flush interval guarantees to be on disk.

A child prints one line per recorded step (the step index, or for ``cosim run`` its progress
bar); the parent notes when each report arrives and kills the child ``run_for_s`` after the
first. Every step reported more than one flush interval, plus a margin for the pipe and the
scheduler, before the kill must be in the file.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Sequence

FLUSH_INTERVAL_S = 1.0
"""Flush interval of the killed runs [s] (the writers' and ``output.flush_s``'s default)."""
MARGIN_S = 0.3
"""Allowance for the pipe and scheduling delay between the child's report and the parent
reading it (2 cores shared with other work)."""
RUN_FOR_S = 3.0
"""How long after its first report the child is killed [s]."""


def kill_after_reports(command: Sequence[str], run_for_s: float = RUN_FOR_S
                       ) -> tuple[list[tuple[int, float]], float]:
    """Start ``command``, which prints one step index per line on standard output, and
    SIGKILL it ``run_for_s`` after its first line. Returns the reports (step, parent clock at
    its arrival) and the parent clock at the kill."""
    with subprocess.Popen(list(command), stdout=subprocess.PIPE, text=True) as child:
        received = []
        try:
            for line in child.stdout:
                now = time.monotonic()
                received.append((int(line), now))
                if now - received[0][1] > run_for_s:
                    break
        finally:
            killed_at = time.monotonic()
            child.send_signal(signal.SIGKILL)
    assert child.returncode == -signal.SIGKILL
    return received, killed_at


def guaranteed_step(reports: Sequence[tuple[int, float]], killed_at: float) -> int:
    """The last step reported more than a flush interval (and the margin) before the kill:
    it and every step before it must be in the file."""
    return max(step for step, seen in reports
               if seen < killed_at - FLUSH_INTERVAL_S - MARGIN_S)
