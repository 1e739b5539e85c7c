"""Open FMU archives safely: checks, refusal reasons and extraction to a safe folder.

pythonfmu-built FMUs crash in ``fmi2Instantiate`` when the unzip folder's path contains ``#``,
``%`` or non-ASCII characters, so FMUs are extracted below a temporary folder whose path has
none of them. Archive entries that would land outside that folder are refused.

The instances of one FMU file in a process share what can be shared: the checked model
description (:func:`inspect_fmu` reads each file once while it is unchanged) and, for FMUs
that may be instantiated more than once per process, one unzip folder and so one loaded
library (:func:`acquire_unzip_folder`, :func:`release_unzip_folder`). A train of ten vehicle
FMUs is then one extraction and one library instead of ten.
"""

from __future__ import annotations

import platform
import re
import shutil
import tempfile
import threading
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path, PurePosixPath

from fmpy.model_description import ModelDescription, read_model_description

from cosim.errors import CosimError


class FmuRefusedError(CosimError, ValueError):
    """An FMU the master cannot use; names the file and the reason."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


_SAFE_PATH = re.compile(r"^[A-Za-z0-9_./\-]+$")


def platform_folder(fmi_version: str = "2.0") -> str:
    """Binaries folder name of this machine for an FMI version.

    FMI 2.0: ``linux64``, ``darwin64``, ``win64``; FMI 3.0: the platform tuple
    ``<architecture>-<system>`` (``x86_64-linux``, ``aarch64-darwin``, ``x86_64-windows``).
    """
    if fmi_version.startswith("3."):
        machine = platform.machine().lower()
        architecture = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
        system = {"Linux": "linux", "Darwin": "darwin", "Windows": "windows"}.get(
            platform.system(), platform.system().lower())
        return f"{architecture}-{system}"
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}.get(platform.system(), "")
    return f"{system}64"


def is_safe_path(path: str | Path) -> bool:
    """True if ``path`` has only ASCII letters, digits and ``_ . / -`` (no ``#``, ``%``, space)."""
    return bool(_SAFE_PATH.match(str(path)))


def safe_temporary_folder(prefix: str = "cosim-fmu-") -> Path:
    """Create a fresh temporary folder whose absolute path passes :func:`is_safe_path`."""
    for base in (tempfile.gettempdir(), "/tmp", "/var/tmp"):
        if is_safe_path(Path(base).resolve()) and Path(base).is_dir():
            folder = Path(tempfile.mkdtemp(prefix=prefix, dir=base)).resolve()
            if is_safe_path(folder):
                return folder
            shutil.rmtree(folder, ignore_errors=True)
    raise CosimError("no temporary folder without '#', '%' or non-ASCII characters in its path")


def _check_entries(path: Path, archive: zipfile.ZipFile) -> None:
    for name in archive.namelist():
        parts = PurePosixPath(name.replace("\\", "/")).parts
        if name.startswith(("/", "\\")) or ".." in parts or (parts and ":" in parts[0]):
            raise FmuRefusedError(path, f"archive entry {name!r} points outside the FMU folder")


@dataclass(frozen=True)
class FmuArchive:
    """A checked FMU file: its model description and, once extracted, its unzip folder."""

    path: Path
    model_description: ModelDescription


SUPPORTED_VERSIONS: tuple[str, ...] = ("2.0", "3.0")
"""The FMI versions the master can couple (FMI 1.0 is not among them)."""


def fmi_release(version: str) -> str | None:
    """``"2.0"`` or ``"3.0"`` for an ``fmiVersion`` attribute (``"3.0"``, ``"3.0.1"`` … are
    FMI 3.0), None for any other version."""
    if version == "2.0":
        return "2.0"
    return "3.0" if version.startswith("3.") else None


def inspect_fmu(path: str | Path, versions: tuple[str, ...] = ("2.0",)) -> FmuArchive:
    """Check that ``path`` is a usable co-simulation FMU of one of ``versions`` for this
    platform. The result for a file is kept while the file is unchanged (same inode, size
    and modification time), so the instances of one FMU share its model description: read
    it, do not modify it.

    Parameters
    ----------
    path
        The ``.fmu`` file.
    versions
        The FMI versions the caller handles, among :data:`SUPPORTED_VERSIONS`: ``("2.0",)``
        for :class:`~cosim.master.fmu.FmuSubsystem` (the default), ``("3.0",)`` for
        :class:`~cosim.master.fmu3.Fmu3Subsystem`, both for
        :func:`~cosim.master.loading.fmu_subsystem`, which picks the class by the model
        description's ``fmiVersion``.

    Raises
    ------
    FmuRefusedError
        Not a file, not a zip archive, an entry escaping the folder, no modelDescription.xml,
        an unreadable model description, an FMI version not in ``versions`` (FMI 1.0 never
        is), a model-exchange-only FMU, or no binary for this platform (FMI 2.0 folders
        ``linux64`` ..., FMI 3.0 folders ``x86_64-linux`` ...).
    """
    path = Path(path)
    if not path.is_file():
        raise FmuRefusedError(path, "no such file")
    return _inspected(path, _file_identity(path), tuple(versions))


def _file_identity(path: Path) -> tuple:
    """What tells one state of a file from another: its resolved path, device, inode, size
    and modification time [ns] (a rebuilt FMU has a new one)."""
    stat = path.stat()
    return (str(path.resolve()), stat.st_dev, stat.st_ino, stat.st_size, stat.st_mtime_ns)


@lru_cache(maxsize=64)
def _inspected(path: Path, identity: tuple, versions: tuple[str, ...]) -> FmuArchive:
    """:func:`inspect_fmu` of one state of a file (``identity``; refusals are not kept)."""
    if not zipfile.is_zipfile(path):
        raise FmuRefusedError(path, "not an FMU: the file is not a zip archive")
    with zipfile.ZipFile(path) as archive:
        _check_entries(path, archive)
        names = set(archive.namelist())
    if "modelDescription.xml" not in names:
        raise FmuRefusedError(path, "not an FMU: modelDescription.xml is missing")
    with zipfile.ZipFile(path) as archive:
        try:
            root = ET.fromstring(archive.read("modelDescription.xml"))
        except ET.ParseError as exc:
            raise FmuRefusedError(path, f"unreadable modelDescription.xml: {exc}") from exc
    version = root.get("fmiVersion", "?")
    if fmi_release(version) not in versions:
        accepted = " and ".join(versions)
        raise FmuRefusedError(
            path, f"FMI version {version} is not supported here (FMI {accepted} co-simulation "
            "only)")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # FMPy raises plain exceptions for malformed XML
        raise FmuRefusedError(path, f"unreadable modelDescription.xml: {exc}") from exc
    if md.coSimulation is None:
        raise FmuRefusedError(path, "model exchange only: the FMU has no CoSimulation interface")
    folder = platform_folder(version)
    binary = f"binaries/{folder}/{md.coSimulation.modelIdentifier}"
    if not any(name.startswith(binary + ".") for name in names):
        raise FmuRefusedError(
            path, f"no binary for this platform ({folder}): {binary}.* is not in the archive"
        )
    return FmuArchive(path=path, model_description=md)


_SHARED_LOCK = threading.Lock()
_SHARED_FOLDERS: dict[tuple, list] = {}
"""File identity → [unzip folder, instances using it]."""


def acquire_unzip_folder(path: str | Path, shared: bool = True) -> Path:
    """The unzip folder of the FMU file ``path`` for one instance, shared by its instances
    in this process: extracted (:func:`extract_fmu`) for the first, the same folder for the
    next ones while the file is unchanged. Each call is matched by one
    :func:`release_unzip_folder`.

    ``shared`` false (an FMU with ``canBeInstantiatedOnlyOncePerProcess``, whose instances
    must not load one library) gives a folder of its own.
    """
    path = Path(path)
    if not shared:
        return extract_fmu(path)
    identity = _file_identity(path)
    with _SHARED_LOCK:
        entry = _SHARED_FOLDERS.get(identity)
        if entry is None or not entry[0].is_dir():
            entry = _SHARED_FOLDERS[identity] = [extract_fmu(path), 0]
        entry[1] += 1
        return entry[0]


def release_unzip_folder(folder: Path) -> None:
    """Give back a folder of :func:`acquire_unzip_folder`; the last user's release removes
    it. A folder that is not shared (one of :func:`extract_fmu`) is removed at once."""
    with _SHARED_LOCK:
        for identity, entry in _SHARED_FOLDERS.items():
            if entry[0] == folder:
                entry[1] -= 1
                if entry[1] > 0:
                    return
                del _SHARED_FOLDERS[identity]
                break
    shutil.rmtree(folder, ignore_errors=True)


def extract_fmu(path: str | Path, folder: Path | None = None) -> Path:
    """Extract a checked FMU into ``folder`` (a fresh safe temporary folder by default).

    Returns the unzip folder; the caller removes it (``shutil.rmtree``) when done.
    """
    path = Path(path)
    target = (folder or safe_temporary_folder()).resolve()
    with zipfile.ZipFile(path) as archive:
        _check_entries(path, archive)
        for member in archive.infolist():
            destination = (target / member.filename).resolve()
            if not destination.is_relative_to(target):
                raise FmuRefusedError(path, f"archive entry {member.filename!r} escapes the folder")
        archive.extractall(target)
    return target
