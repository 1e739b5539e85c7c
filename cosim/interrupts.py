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

__all__ = ["DeferredInterrupt", "act_as_first_ctrl_c"]


class _Note:
    """Whether SIGINT arrived since the outermost context was entered."""

    noted = False


def _note(signum: int, frame: FrameType | None) -> None:
    if _Note.noted:  # the second Ctrl-C: at once, wherever we are
        raise KeyboardInterrupt
    _Note.noted = True


class DeferredInterrupt:
    """Context manager: SIGINT noted while inside, raised by :meth:`check`.

    It takes over SIGINT only from Python's default handler, and only in the main thread
    (where signal handlers run). Inside another :class:`DeferredInterrupt` it shares the
    outer one's note. With SIGINT ignored or handled by the application it changes nothing
    and :meth:`check` never raises.
    """

    def __init__(self) -> None:
        self._previous: object = None
        self._installed = False

    def __enter__(self) -> DeferredInterrupt:
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            _Note.noted = False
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
        return signal.getsignal(signal.SIGINT) is _note and _Note.noted

    def check(self) -> None:
        """Raise :class:`KeyboardInterrupt` if SIGINT was noted."""
        if self.noted:
            raise KeyboardInterrupt("interrupted (Ctrl-C)")



def act_as_first_ctrl_c() -> None:
    """Do what a first Ctrl-C does now, without the escalation of a second one: inside a
    :class:`DeferredInterrupt` note it (its :meth:`~DeferredInterrupt.check` raises), else
    raise :class:`KeyboardInterrupt`. For a signal handler of a stop request from another
    process that may come on top of the terminal's Ctrl-C (a second SIGINT would raise
    wherever the program is)."""
    if signal.getsignal(signal.SIGINT) is _note:
        _Note.noted = True
        return
    raise KeyboardInterrupt("interrupted (Ctrl-C)")
