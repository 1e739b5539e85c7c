"""Python's cyclic garbage collector during a run: its young generations only.

A full collection traverses every object the process holds: after a monolithic run's
set-up of the paper case about 160 000 (numba's loaded kernels and types, SciPy, the
models), 40–80 ms a traversal. The allocation bursts of a run's set-up (numba loading its
cached kernels) trigger two of them, about 0.1 s of a 5–6 s run (``docs/performance.md``).
Inside :func:`young_collections_only` (a run, ``cosim.study.run.run_plan``, and a worker
process of vehicle FMUs, ``cosim.master.remote``) the collector goes on collecting its two young
generations, which is where the cycles a step makes die, and leaves the oldest one until
the last run in the process has ended: the thresholds are then restored, and the next
collection that reaches the oldest generation takes whatever a run left there.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["FULL_COLLECTIONS_DEFERRED", "young_collections_only"]

FULL_COLLECTIONS_DEFERRED = 1_000_000
"""The oldest generation's threshold during a run: the count of young-generation
collections after which CPython would consider a full one (10 by default)."""

_lock = threading.Lock()
_runs = 0
_saved: tuple[int, int, int] | None = None


@contextmanager
def young_collections_only() -> Iterator[None]:
    """No full collections while inside (in any thread of the process), the thresholds of
    the young generations as they are; on leaving the last such block, the thresholds as
    they were before the first."""
    global _runs, _saved
    with _lock:
        if _runs == 0:
            _saved = gc.get_threshold()
            gc.set_threshold(_saved[0], _saved[1], FULL_COLLECTIONS_DEFERRED)
        _runs += 1
    try:
        yield
    finally:
        with _lock:
            _runs -= 1
            if _runs == 0 and _saved is not None:
                gc.set_threshold(*_saved)
                _saved = None
