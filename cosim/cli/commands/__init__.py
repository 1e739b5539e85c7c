"""Subcommands of the ``cosim`` command line, one module each (see :mod:`cosim.cli`)."""

from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    """Argument type of counts such as ``--workers``: an integer of at least 1.

    Raises
    ------
    argparse.ArgumentTypeError
        ``text`` is not an integer or is below 1 (argparse prints it and exits with 2).
    """
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value
