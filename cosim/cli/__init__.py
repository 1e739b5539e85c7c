"""The ``cosim`` command line.

Each subcommand is a module in :mod:`cosim.cli.commands` defining

``COMMAND``
    the subcommand's name (``"modes"``),
``HELP``
    a one-line description,
``configure(parser)``
    adds its arguments to an :class:`argparse.ArgumentParser`,
``run(args) -> int``
    does the work and returns the exit status.

Modules are discovered at start-up, so adding a subcommand means adding one file.
Any :class:`cosim.errors.CosimError` is reported as a message on standard error with exit
status 2; other exceptions propagate with their traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import sys
from collections.abc import Sequence
from types import ModuleType

from cosim import __version__
from cosim.errors import CosimError


def _command_modules() -> list[ModuleType]:
    from cosim.cli import commands

    modules = []
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "COMMAND"):
            modules.append(module)
    return sorted(modules, key=lambda m: m.COMMAND)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one subparser per command module."""
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Seismic co-simulation of trains running over railway bridges (FMI 2.0).",
    )
    parser.add_argument("--version", action="version", version=f"cosim {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _command_modules():
        doc = (module.__doc__ or module.HELP).strip()
        p = sub.add_parser(
            module.COMMAND,
            help=module.HELP,
            description=doc,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.configure(p)
        p.set_defaults(_run=module.run)
    return parser


def _tolerate_unencodable_output() -> None:
    """Print what the terminal's encoding cannot show as "?" rather than fail: the messages,
    tables and help use characters such as "–", "Δ", "²" and "τ", which a Latin-1 or ASCII
    locale cannot encode (Python's UTF-8 mode covers only the C locale)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None and (stream.encoding or "").lower().replace("-", "") != "utf8":
            reconfigure(errors="replace")


def _drop_standard_output() -> None:
    """Point standard output at the null device, so that the interpreter's last flush
    does not fail on the closed pipe again (the recipe of Python's ``signal`` docs)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cosim`` console script; returns the exit status."""
    _tolerate_unencodable_output()
    parser = build_parser()
    args = parser.parse_args(argv)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0
    try:
        status = int(args._run(args) or 0)
        sys.stdout.flush()  # here, where a closed pipe is still ours to handle
        return status
    except BrokenPipeError:  # `cosim summary X.h5 | head`: the reader has what it wanted
        _drop_standard_output()
        return 141  # 128 + SIGPIPE, as a shell reports a command a closed pipe ended
    except CosimError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cosim {args.command}: interrupted", file=sys.stderr)
        return 130
