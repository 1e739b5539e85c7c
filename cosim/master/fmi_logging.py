"""One process-wide FMI logger, dispatching each message to the instance that sent it.

FMPy formats the variadic arguments of FMI log messages in a native proxy that keeps a single
logger for the whole process: every ``addLoggerProxy`` call replaces it. A per-instance
Python callback would dangle once its instance is freed, and the next message of any other
FMU would crash the process. This module therefore owns one permanent callback structure
and points the proxy back at it before every instantiation; messages are routed by instance
name to the handler registered for that name.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from ctypes import byref

from fmpy.fmi2 import (
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)

log = logging.getLogger(__name__)

MessageHandler = Callable[[int, str], None]
"""Receives the FMI status (0 OK … 4 Fatal) and the formatted message."""

_HANDLERS: dict[str, MessageHandler] = {}
_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


def _dispatch(_env, instance, status, category, message) -> None:
    name = instance.decode("utf-8", "replace") if instance else ""
    text = message.decode("utf-8", "replace") if message else ""
    handler = _HANDLERS.get(name)
    if handler is not None:
        handler(int(status), text)
    else:
        log.log(logging.WARNING if status >= 1 else logging.DEBUG, "%s [%s] %s", name,
                _STATUS[min(int(status), 5)], text)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_CALLBACKS: list[fmi2CallbackFunctions] = []


def shared_callbacks() -> fmi2CallbackFunctions:
    """The callback structure to pass to ``fmi2Instantiate``; call it before each
    instantiation (it re-points FMPy's proxy at the permanent logger)."""
    from fmpy.logging import addLoggerProxy

    if not _CALLBACKS:
        callbacks = fmi2CallbackFunctions()
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        _CALLBACKS.append(callbacks)
    callbacks = _CALLBACKS[0]
    callbacks.logger = _LOGGER  # the proxy replaced it by itself on the previous call
    addLoggerProxy(byref(callbacks))
    return callbacks


def register(instance: str, handler: MessageHandler) -> None:
    """Route the messages of FMU instance ``instance`` to ``handler``."""
    _HANDLERS[instance] = handler


def unregister(instance: str, handler: MessageHandler | None = None) -> None:
    """Stop routing messages of ``instance`` (later messages are logged here); with
    ``handler``, only if that handler is still the registered one."""
    if handler is None or _HANDLERS.get(instance) == handler:
        _HANDLERS.pop(instance, None)
