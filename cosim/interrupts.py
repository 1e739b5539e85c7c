"""Ctrl-C taken at points of our choosing: between macro steps, between cases.

Python's own SIGINT handler raises :class:`KeyboardInterrupt` in whatever the main thread
is running at that moment, and two kinds of code there swallow it:

- a pythonfmu slave: the FMU's wrapper turns any exception of the slave into an FMI error
  status, so an interrupt inside a vehicle step becomes a rejected step (fmi2Discard),
  which the master retries in halves, and the run goes on;
- a weakref callback or ``__del__`` (the garbage collector runs them at any allocation, and
  Dask's client makes many): Python prints "Exception ignored in ..." and goes on.

:class:`DeferredInterrupt` installs a handler that only notes the signal;
:meth:`DeferredInterrupt.check`, called where stopping is clean (the master before each
macro step, the monolithic loop likewise, a sweep between cases), raises it. A second
Ctrl-C, for when the first seems to do nothing, raises at once wherever the program is.
Contexts nest: an inner one (a run inside a sweep's process, say) leaves the outer handler
in place and its :meth:`~DeferredInterrupt.check` sees the outer one's note.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

__all__ = ["DeferredInterrupt", "stop_requested", "take_stop_requests"]


class _Note:
    """Whether SIGINT arrived since the outermost context was entered (``noted``), and
    whether a stop was requested in this process (``pending``, :func:`take_stop_requests`)."""

    noted = False
    pending = False


def _note(signum: int, frame: FrameType | None) -> None:
    if _Note.noted:  # the second Ctrl-C: at once, wherever we are
        raise KeyboardInterrupt
    _Note.noted = True


class DeferredInterrupt:
    """Context manager: SIGINT noted while inside, raised by :meth:`check`.

    It takes over SIGINT only from Python's default handler or from
    :func:`take_stop_requests`, and only in the main thread (where signal handlers run).
    Inside another :class:`DeferredInterrupt` it shares the outer one's note. With SIGINT
    ignored or handled by the application it changes nothing and :meth:`check` never
    raises.
    """

    def __init__(self) -> None:
        self._previous: object = None
        self._installed = False

    def __enter__(self) -> DeferredInterrupt:
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) in (signal.default_int_handler, _request)):
            _Note.noted = _Note.pending  # a stop requested before: noted from the start
            self._previous = signal.signal(signal.SIGINT, _note)
            self._installed = True
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)  # type: ignore[arg-type]
            self._installed = False
            _Note.noted = False

    @property
    def noted(self) -> bool:
        """Whether SIGINT arrived (and was noted by a context of this kind)."""
        return _Note.noted and signal.getsignal(signal.SIGINT) is _note  # the flag first:
        # the runs ask every step, and getsignal makes an enum of the signal each time

    def check(self) -> None:
        """Raise :class:`KeyboardInterrupt` if SIGINT was noted."""
        if self.noted:
            raise KeyboardInterrupt("interrupted (Ctrl-C)")


def _request(signum: int, frame: FrameType | None) -> None:
    _Note.pending = True
    if signal.getsignal(signal.SIGINT) is _note:
        _Note.noted = True


def take_stop_requests(*signums: int) -> None:
    """Take the signals ``signums`` (in the main thread) as requests to stop that never
    raise where they land: inside a :class:`DeferredInterrupt` they are noted (its
    :meth:`~DeferredInterrupt.check` raises), before one they are kept and the next
    :class:`DeferredInterrupt` starts noted (:func:`stop_requested` tells). For a worker
    process whose parent stops its runs (the terminal's Ctrl-C may come too; a second
    SIGINT would otherwise raise wherever the run is, set-up included)."""
    for signum in signums:
        signal.signal(signum, _request)


def stop_requested() -> bool:
    """Whether a signal of :func:`take_stop_requests` arrived in this process."""
    return _Note.pending
