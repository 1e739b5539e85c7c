"""How many cores a run may use (``solver.cores``), within its process's share.

A co-simulation uses ``solver.cores`` cores at once: its vehicle FMUs in that many
processes (:mod:`cosim.study.cosim_backend`; the monolithic solver uses one). A study
running its cases in parallel gives each of its worker processes a share of the machine's
cores (:func:`limit_cores`), so that W runs at once do not each start their own workers on
the same cores.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["allowed_cores", "available_cores", "cores_limited", "limit_cores"]

log = logging.getLogger(__name__)

_core_limit: int | None = None


def limit_cores(limit: int | None) -> None:
    """Let every later run in this process use at most ``limit`` cores, whatever its
    ``solver.cores`` (``None``: no limit)."""
    global _core_limit
    _core_limit = limit


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # no affinity on this platform
        return max(1, os.cpu_count() or 1)


def allowed_cores(cores: int) -> int:
    """``cores`` within the limit of :func:`limit_cores` and the cores this process may run
    on (logged when cut: more busy processes than cores only slow each other down)."""
    limit = available_cores() if _core_limit is None else min(_core_limit, available_cores())
    if cores > limit:
        log.info("solver.cores = %d: %d, this process's share of the cores", cores, limit)
        return limit
    return cores


@contextmanager
def cores_limited(limit: int | None) -> Iterator[None]:
    """:func:`limit_cores` for the runs inside the ``with`` block; the limit before it
    afterwards."""
    previous = _core_limit
    limit_cores(limit)
    try:
        yield
    finally:
        limit_cores(previous)
