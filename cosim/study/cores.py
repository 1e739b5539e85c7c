"""How many cores a run may use (``solver.cores``), within its process's share.

A co-simulation uses ``solver.cores`` cores at once: its vehicle FMUs in that many
processes (:mod:`cosim.study.cosim_backend`; the monolithic solver uses one). A study
running its cases in parallel gives each of its worker processes a share of the machine's
cores (:func:`limit_cores`), so that W runs at once do not each start their own workers on
the same cores.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["allowed_cores", "cores_limited", "limit_cores"]

log = logging.getLogger(__name__)

_core_limit: int | None = None


def limit_cores(limit: int | None) -> None:
    """Let every later run in this process use at most ``limit`` cores, whatever its
    ``solver.cores`` (``None``: no limit)."""
    global _core_limit
    _core_limit = limit


def allowed_cores(cores: int) -> int:
    """``cores`` within the limit of :func:`limit_cores` (logged when cut)."""
    if _core_limit is not None and cores > _core_limit:
        log.info("solver.cores = %d: %d, this process's share of the cores", cores,
                 _core_limit)
        return _core_limit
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
