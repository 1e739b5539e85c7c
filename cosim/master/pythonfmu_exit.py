"""A crash at process exit in FMUs built by pythonfmu, and what the master does against it.

The shared library that every pythonfmu FMU carries (pythonfmu 0.7) keeps the guard of the
Python interpreter it runs in (``PyState``) in a static ``std::shared_ptr`` and empties that
pointer again from a library destructor, ``finalizePythonInterpreter``. At process exit the
C++ runtime destroys the static first (its ``__cxa_atexit`` handler runs before the loader's
``_dl_fini`` calls the destructor), so the destructor then releases a control block that
is already freed: a use-after-free in every process that instantiated such an FMU
(valgrind reports it as an invalid read in ``finalizePythonInterpreter``; PythonFMU
issues 228 and 229). Whether it does harm depends on the state of the heap at exit; where it
does, the process aborts after its work is done (SIGABRT; glibc reports "corrupted
double-linked list" or "free(): corrupted unsorted chunks"), its results written but its
exit status lost: fresh processes that had loaded the vehicle FMU did so in checkouts under
some paths and not under others. The library is never unloaded
before exit: its unique C++ symbols make ``dlclose`` a no-op.

The library exports that function. Called right after instantiation it destroys the guard
and empties the pointer, so the destructor has nothing to release at exit. The instances
never hold the guard (``createInstance`` hands them a copy of its arguments before it stores
the guard there), and in a Python host the guard has nothing to do: Python is initialised
before the FMU is loaded, so its thread ends at once and it never finalises the
interpreter. The next instantiation makes a new guard.

Contract: :func:`instantiating` wraps each ``fmi2Instantiate`` (or
``fmi3InstantiateCoSimulation``) of an FMPy slave; it serialises instantiations within the
process (the library writes the pointer without a lock) and releases the guard afterwards,
also when instantiation failed (the guard is made before the instance). FMUs from other
tools are left alone: the function is called only when the model description names
pythonfmu as the generation tool and the library exports it.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = [
    "GUARD_RELEASE_SYMBOL", "built_by_pythonfmu", "instantiating", "release_interpreter_guard",
]

#: the exported function that empties the library's static pointer to its interpreter guard
GUARD_RELEASE_SYMBOL = "finalizePythonInterpreter"

_INSTANTIATION = threading.Lock()


def built_by_pythonfmu(generation_tool: str | None) -> bool:
    """True for a model description whose ``generationTool`` is pythonfmu (any version)."""
    return (generation_tool or "").strip().lower().startswith("pythonfmu")


def release_interpreter_guard(slave: Any, generation_tool: str | None) -> bool:
    """Drop the library-wide reference to the interpreter guard of a pythonfmu FMU's library
    (``slave.dll``, an FMPy slave's ctypes library); return True when it was released.

    Does nothing (and returns False) for FMUs of other tools, for libraries that do not
    export the function and for a slave whose library did not load."""
    if not built_by_pythonfmu(generation_tool):
        return False
    library = getattr(slave, "dll", None)
    if library is None:
        return False
    try:
        release = getattr(library, GUARD_RELEASE_SYMBOL)
    except AttributeError:
        return False
    release.argtypes = []
    release.restype = None
    release()
    return True


@contextmanager
def instantiating(slave: Any, generation_tool: str | None) -> Iterator[None]:
    """Around the instantiation of ``slave``: one instantiation at a time in the process,
    and the pythonfmu library's guard released after it, whether it succeeded or not."""
    with _INSTANTIATION:
        try:
            yield
        finally:
            release_interpreter_guard(slave, generation_tool)
