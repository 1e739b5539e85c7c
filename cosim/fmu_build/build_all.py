"""Build the three FMUs into one folder, skipping those whose sources are unchanged.

An FMU is rebuilt when its stamp file (``<name>.fmu.stamp``: a SHA-256 over the source files
it is built from and the build options) differs from the current sources, or when the FMU
is missing; otherwise it is reported as up to date. This makes ``cosim build-fmus`` cheap
to repeat (``make test`` calls it every time).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from cosim.fmu_build.c_vehicle import SOURCE as C_SOURCE
from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.fmu_build.python_fmus import PACKAGE_CHOOSER, build_bridge_fmu, build_vehicle_fmu
from cosim.paths import DEFAULT_FMU_DIR, REPO_ROOT

__all__ = ["BuildReport", "build_all"]

log = logging.getLogger(__name__)

_BUILD_CODE = sorted((REPO_ROOT / "cosim" / "fmu_build").glob("*.py")) + sorted(
    (REPO_ROOT / "cosim" / "interface").glob("*.py")
)


@dataclass(frozen=True)
class BuildReport:
    """What :func:`build_all` did for one FMU.

    Attributes
    ----------
    path
        The FMU file.
    rebuilt
        Whether it was built in this call (``False``: up to date).
    """

    path: Path
    rebuilt: bool


def _package_files(package: str) -> list[Path]:
    root = REPO_ROOT / package
    return sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts)


def _digest(files: Iterable[Path], options: str) -> str:
    sha = hashlib.sha256(options.encode())
    for path in files:
        sha.update(str(path.relative_to(REPO_ROOT)).encode())
        sha.update(path.read_bytes())
    return sha.hexdigest()


def _build_if_needed(path: Path, files: list[Path], options: str,
                     build: Callable[[Path], Path], force: bool) -> BuildReport:
    stamp = path.with_name(path.name + ".stamp")
    digest = _digest(files + _BUILD_CODE, options)
    if not force and path.is_file() and stamp.is_file() and stamp.read_text() == digest:
        log.info("%s is up to date", path)
        return BuildReport(path, False)
    log.info("building %s", path)
    build(path)
    stamp.write_text(digest)
    return BuildReport(path, True)


def build_all(out: str | Path | None = None, n_contacts: int = 80,
              force: bool = False) -> list[BuildReport]:
    """Build ``bridge.fmu``, ``vehicle.fmu`` and ``vehicle_c.fmu``.

    Parameters
    ----------
    out
        Destination folder (created); ``fmus/build`` when ``None``.
    n_contacts
        Contact slots of the bridge FMU (structural parameter).
    force
        Rebuild even when up to date.

    Returns
    -------
    list of BuildReport
        One per FMU, in the order bridge, vehicle, vehicle_c.

    Raises
    ------
    ValueError
        If ``n_contacts`` < 1.
    ConfigurationError
        If the C compiler is missing or fails.
    """
    if n_contacts < 1:
        raise ValueError(f"n_contacts must be at least 1, got {n_contacts}")
    folder = Path(out) if out is not None else DEFAULT_FMU_DIR
    folder.mkdir(parents=True, exist_ok=True)
    physics = [*_package_files("bridge_fmu"), *_package_files("vehicle_fmu"), PACKAGE_CHOOSER]
    return [
        _build_if_needed(folder / "bridge.fmu", physics, f"n_contacts={n_contacts}",
                         lambda p: build_bridge_fmu(p, n_contacts), force),
        _build_if_needed(folder / "vehicle.fmu", [*_package_files("vehicle_fmu"), PACKAGE_CHOOSER],
                         "",
                         build_vehicle_fmu, force),
        _build_if_needed(folder / "vehicle_c.fmu", [C_SOURCE], "", build_c_vehicle, force),
    ]
