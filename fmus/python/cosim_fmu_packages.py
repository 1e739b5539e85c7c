"""Which copy of its physics packages a pythonfmu slave of this project imports.

Bundled in the ``resources/`` folder of ``bridge.fmu`` and ``vehicle.fmu`` (next to the slave
module) by ``cosim.fmu_build.python_fmus``. pythonfmu puts the extracted ``resources/`` folder
first on ``sys.path``, so a slave would import the packages bundled there. Their compiled
kernels (numba, ``cache=True``) keep their cache beside the sources, that is in the extracted
folder, which every new instance or process gets afresh: each would compile the kernels again
(about 20 s). When the same packages are installed (``pip install`` of this project), the
slave imports that copy instead, whose cache persists, but only when it is byte-identical to
the bundled one (same Python sources and data files), so the FMU runs exactly the code it
carries. Without an identical installed copy the bundled one is used, as before.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Iterable
from pathlib import Path

__all__ = ["code_conflict", "package_digest", "prefer_installed"]

RESOURCES = Path(__file__).resolve().parent

#: files that are not part of a package's content (caches; the slave modules, which the
#: FMU build leaves out of the bundled copy)
_IGNORED_DIRS = {"__pycache__"}


def _ignored(path: Path) -> bool:
    return (any(part in _IGNORED_DIRS for part in path.parts) or path.suffix == ".pyc"
            or (path.name.startswith("cosim_") and path.name.endswith("_slave.py")))


def package_digest(folder: Path) -> str:
    """SHA-256 over the relative paths and contents of a package's files (caches and slave
    modules excluded)."""
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        relative = path.relative_to(folder)
        if _ignored(relative):
            continue
        digest.update(relative.as_posix().encode("utf-8") + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _installed_folder(package: str) -> Path | None:
    """The folder of ``package`` as found without this resources folder on the path."""
    saved = list(sys.path)
    try:
        sys.path[:] = [p for p in saved if Path(p or ".").resolve() != RESOURCES]
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        return None
    finally:
        sys.path[:] = saved
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(next(iter(spec.submodule_search_locations))).resolve()
    return None if folder == (RESOURCES / package).resolve() else folder


def prefer_installed(packages: Iterable[str]) -> list[str]:
    """Import each package from its installed copy where that is identical to the bundled
    one; return the names imported so. Does nothing for a package already imported."""
    packages = [p for p in packages if p not in sys.modules]
    chosen = []
    for package in packages:
        installed = _installed_folder(package)
        bundled = RESOURCES / package
        if installed is None or not bundled.is_dir():
            continue
        if package_digest(installed) == package_digest(bundled):
            chosen.append(package)
    if not chosen:
        return []
    saved = list(sys.path)
    try:
        sys.path[:] = [p for p in saved if Path(p or ".").resolve() != RESOURCES]
        for package in chosen:
            importlib.import_module(package)
    finally:
        sys.path[:] = saved
    return chosen


_DIGESTS: dict[Path, str] = {}


def _digest_of(path: Path) -> str:
    """:func:`package_digest` of a package folder, or the SHA-256 of a module file; kept per
    path (an extracted FMU does not change while it is loaded)."""
    found = _DIGESTS.get(path)
    if found is None:
        if path.is_dir():
            found = package_digest(path)
        elif path.is_file():
            found = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            return ""  # gone (an extraction deleted after its modules were loaded)
        _DIGESTS[path] = found
    return found


def code_conflict(resources: Path, modules: Iterable[str]) -> str | None:
    """Why an instance of the FMU extracted with ``resources`` would not run its own code,
    or None.

    pythonfmu runs every FMU in the host's interpreter, and Python imports a module once per
    process: a slave module or package of the same name that another FMU loaded first is
    the one an instance of this FMU runs. That is harmless when the loaded copy is
    identical to the one in ``resources`` (or is that one); otherwise the instance would
    silently run the other FMU's model. ``modules``: the slave module's name and its
    packages', each compared with ``resources/<name>.py`` or ``resources/<name>/``.
    """
    for name in modules:
        module = sys.modules.get(name)
        if module is None or getattr(module, "__file__", None) is None:
            continue
        loaded = Path(module.__file__).resolve()
        package = hasattr(module, "__path__")
        if package:
            loaded = loaded.parent
        # the loaded copy's digest is kept while its files exist (the first instance's
        # extraction is deleted when it is freed; the module stays imported)
        loaded_digest = _digest_of(loaded)
        bundled = (resources / name if package else resources / f"{name}.py").resolve()
        if not bundled.exists() or loaded == bundled:
            continue
        if not loaded_digest or loaded_digest != _digest_of(bundled):
            return (f"this process already runs another copy of {name!r} (from {loaded}), "
                    f"which differs from the one this FMU carries ({bundled}): one process "
                    "runs one copy of a module name, so this instance would run the other "
                    "FMU's code; run this FMU in a process of its own")
        if package and not loaded.exists():  # the same code, but its data files are gone
            return (f"the package {name!r} this process runs was loaded from {loaded}, an "
                    "FMU extraction deleted since, and reads its data files from there; "
                    "run this FMU in a process of its own")
    return None
