"""Functions named ``"package.module:function"``, imported when first needed.

Sweeps name their case runner and metrics reader this way, so a sweep file can choose them,
worker processes import them themselves, and a missing implementation is reported when a
sweep is started rather than when :mod:`cosim.batch` is imported.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from cosim.errors import CosimError


class MissingFunctionError(CosimError, LookupError):
    """A ``module:function`` reference that cannot be imported or does not name a callable."""

    def __init__(self, reference: str, what: str, reason: str) -> None:
        self.reference = reference
        super().__init__(f"{what} {reference!r} is not available: {reason}")


def resolve(reference: str, what: str = "function") -> Callable[..., Any]:
    """Import ``"package.module:function"`` and return the function.

    Parameters
    ----------
    reference
        Module path and attribute, separated by a colon.
    what
        What the function is for ("case runner"), used in the error message.

    Raises
    ------
    MissingFunctionError
        The module cannot be imported, lacks the attribute, or the attribute is not callable.
    """
    module_name, sep, attribute = reference.partition(":")
    if not sep or not module_name or not attribute:
        raise MissingFunctionError(reference, what, "expected 'package.module:function'")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise MissingFunctionError(
            reference, what, f"module {exc.name!r} not found (is it installed or written yet?)"
        ) from exc
    target: Any = module
    for part in attribute.split("."):
        if not hasattr(target, part):
            raise MissingFunctionError(reference, what, f"{module_name} has no {attribute!r}")
        target = getattr(target, part)
    if not callable(target):
        raise MissingFunctionError(reference, what, f"{attribute!r} is not callable")
    return target
