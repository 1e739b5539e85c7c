"""Where the project finds its files: repository root, FMU build output, shared data.

The shared reference data (ground-motion records) are not part of the project; they are
looked up in ``$COSIM_SHARED`` when it is set (an empty value, or a folder that is not
there, means there are none), else in ``../shared`` beside the repository.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
"""Root of the source tree (the folder holding ``pyproject.toml``)."""

FMU_SOURCES = REPO_ROOT / "fmus"
"""Build sources of the FMUs (C code, build scripts)."""

DEFAULT_FMU_DIR = REPO_ROOT / "fmus" / "build"
"""Where ``cosim build-fmus`` puts the built ``.fmu`` files by default."""


def shared_dir() -> Path | None:
    """Return the shared data folder, or ``None`` when it is not there."""
    env = os.environ.get("COSIM_SHARED")
    if env is None:
        path = REPO_ROOT.parent / "shared"
    elif env:
        path = Path(env)
    else:  # set and empty: no shared data
        return None
    return path if path.is_dir() else None


def ground_motion_dir() -> Path | None:
    """Return the folder of the shared PEER records, or ``None`` when it is not there."""
    base = shared_dir()
    if base is None:
        return None
    path = base / "ground-motions"
    return path if path.is_dir() else None
