"""Ctrl-C taken at points of our choosing while a sweep waits for its cases.

Python's own SIGINT handler raises :class:`KeyboardInterrupt` in whatever the main thread
is running at that moment. When that is a weakref callback or a ``__del__`` (the garbage
collector runs them at any allocation, and Dask's client makes many), Python prints
"Exception ignored in ..." and goes on: the interrupt is lost and the sweep runs to its
end. :class:`DeferredInterrupt` installs a handler that only notes the signal;
:meth:`DeferredInterrupt.check` raises it where the caller can act on it (between cases).
A second Ctrl-C, for when the first seems to do nothing, raises at once.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType, TracebackType

from distributed import Future, as_completed

POLL_S = 0.05
"""Seconds between looks for a finished case or a noted interrupt [s]."""


class DeferredInterrupt:
    """Context manager: SIGINT noted while inside, raised by :meth:`check`.

    It takes over SIGINT only from Python's default handler, and only in the main thread
    (where signal handlers run); elsewhere, or when SIGINT is ignored or handled by the
    application, it changes nothing and :meth:`check` never raises.
    """

    def __init__(self) -> None:
        self.noted = False
        self._previous: object = None
        self._installed = False

    def __enter__(self) -> DeferredInterrupt:
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self._previous = signal.signal(signal.SIGINT, self._note)
            self._installed = True
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)  # type: ignore[arg-type]
            self._installed = False

    def _note(self, signum: int, frame: FrameType | None) -> None:
        if self.noted:  # the second Ctrl-C: at once, wherever we are
            raise KeyboardInterrupt
        self.noted = True

    def check(self) -> None:
        """Raise :class:`KeyboardInterrupt` if SIGINT arrived since entering."""
        if self.noted:
            raise KeyboardInterrupt


def finished_in_turn(futures: object, interrupt: DeferredInterrupt) -> Iterator[Future]:
    """The futures as they finish, like :class:`distributed.as_completed`, with
    ``interrupt`` checked at least every :data:`POLL_S` seconds while waiting and before
    each future is handed out."""
    pending = as_completed(futures)
    while True:
        interrupt.check()
        if pending.has_ready():
            yield next(pending)
        elif pending.is_empty():
            return
        else:
            time.sleep(POLL_S)
