"""Subcommands of the ``cosim`` command line, one module each (see :mod:`cosim.cli`)."""
