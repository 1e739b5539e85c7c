"""The command line lists its subcommands and reports errors as messages."""

from __future__ import annotations

import subprocess
import sys

from cosim.cli import build_parser, main


def test_help_lists_every_command_module(capsys):
    from cosim.cli import _command_modules

    parser = build_parser()
    text = parser.format_help()
    for module in _command_modules():
        assert module.COMMAND in text


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "usage: cosim" in capsys.readouterr().out


def test_console_entry_point_runs():
    out = subprocess.run(
        [sys.executable, "-m", "cosim", "--help"], capture_output=True, text=True, check=True
    )
    assert "COMMAND" in out.stdout
