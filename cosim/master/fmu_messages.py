"""The messages an FMU logged, kept for the error that reports a refused FMI call.

An FMU says why a call failed through its logger callback, before the call returns, and may
log other things around it (progress at info level before, clean-up after). The error the
master raises names the message that fits the status returned: the latest one logged at that
severity or above, else the latest warning or worse, else the latest message of any kind,
marked as such (it may belong to an earlier call). The log is emptied once an error has
taken its reason, so a later failure does not report an old message.

FMI 2.0 and 3.0 order their statuses alike: OK 0, Warning 1, Discard 2, Error 3, Fatal 4
(FMI 2.0's Pending 5 is matched like Fatal).
"""

from __future__ import annotations

from collections import deque

__all__ = ["RecentMessages"]

_WARNING, _FATAL = 1, 4


class RecentMessages:
    """The last ``keep`` messages an FMU logged since the last error took its reason.

    Parameters
    ----------
    keep
        How many messages are kept (the oldest are dropped).
    """

    def __init__(self, keep: int = 32) -> None:
        self._items: deque[tuple[int, str]] = deque(maxlen=keep)

    def add(self, status: int, text: str) -> None:
        """Keep a message the FMU logged with ``status``."""
        self._items.append((int(status), text))

    def clear(self) -> None:
        """Drop the kept messages."""
        self._items.clear()

    def at_least(self, status: int) -> list[str]:
        """The kept messages logged with ``status`` or worse, oldest first."""
        return [text for level, text in self._items if level >= status]

    @property
    def last(self) -> str:
        """The latest message ("" if none)."""
        return self._items[-1][1] if self._items else ""

    def reason(self, status: int) -> str:
        """The message that says why a call returned ``status`` (see the module docstring),
        ``""`` when none was logged; the kept messages are dropped."""
        wanted = min(int(status), _FATAL)
        items = list(self._items)
        self._items.clear()
        for floor in (wanted, _WARNING):
            found = next((text for level, text in reversed(items) if level >= floor), None)
            if found is not None:
                return found
        return f"the last message logged: {items[-1][1]}" if items else ""
