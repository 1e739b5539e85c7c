"""Ctrl-C noted by the handler, raised at the next check, never lost."""

from __future__ import annotations

import signal
import sys

import pytest

from cosim.interrupts import DeferredInterrupt


@pytest.fixture(autouse=True)
def _default_sigint():
    """Python's default SIGINT handler for each test, whatever the test run inherited (a run
    started in the background by a shell without job control has SIGINT ignored)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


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


def test_an_inner_context_sees_the_outer_note_and_leaves_its_handler():
    """A run inside a sweep's process: the inner context installs nothing, its check raises
    on the outer one's note, and leaving it keeps the outer handler in place."""
    with DeferredInterrupt() as outer:
        handler = signal.getsignal(signal.SIGINT)
        with DeferredInterrupt() as inner:
            assert signal.getsignal(signal.SIGINT) is handler
            signal.raise_signal(signal.SIGINT)
            with pytest.raises(KeyboardInterrupt, match="Ctrl-C"):
                inner.check()
        assert signal.getsignal(signal.SIGINT) is handler
        assert outer.noted
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert not DeferredInterrupt().noted
