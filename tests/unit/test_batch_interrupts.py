"""Ctrl-C during a sweep: noted by the handler, raised between cases, never lost."""

from __future__ import annotations

import signal
import sys

import pytest

from cosim.batch.interrupts import DeferredInterrupt


class _InterruptsWhenCollected:
    """Sends SIGINT from its ``__del__``, where the garbage collector runs it."""

    def __del__(self) -> None:
        signal.raise_signal(signal.SIGINT)


def test_python_loses_an_interrupt_that_arrives_in_a_finaliser(monkeypatch):
    """The failure the deferred handler is for: the default handler raises inside
    ``__del__``, where Python hands the exception to ``sys.unraisablehook`` (which prints
    "Exception ignored in ...") and carries on."""
    lost: list[type[BaseException]] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: lost.append(u.exc_type))
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    obj = _InterruptsWhenCollected()
    del obj  # no KeyboardInterrupt reaches this frame
    assert lost == [KeyboardInterrupt]


def test_an_interrupt_in_a_finaliser_is_raised_by_the_next_check():
    with DeferredInterrupt() as interrupt:
        interrupt.check()  # nothing noted yet
        obj = _InterruptsWhenCollected()
        del obj
        assert interrupt.noted
        with pytest.raises(KeyboardInterrupt):
            interrupt.check()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_second_interrupt_is_raised_at_once():
    with DeferredInterrupt(), pytest.raises(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
        signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_sigint_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with DeferredInterrupt() as interrupt:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal.raise_signal(signal.SIGINT)
            interrupt.check()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
