"""Errors of the results layer."""

from __future__ import annotations

from cosim.errors import CosimError


class RunFileError(CosimError, ValueError):
    """A run file that cannot be written or read as a cosim run file; names the file."""

    def __init__(self, path: object, message: str) -> None:
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")
