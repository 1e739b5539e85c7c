"""Which copy of the physics packages the pythonfmu slaves import
(``fmus/python/cosim_fmu_packages.py``, bundled in both FMUs).

An FMU extracted to a fresh folder must import the installed packages when they are
byte-identical to its bundled copy (their compiled kernels' cache persists beside them), and
its own copy otherwise. Each case loads the FMU with FMPy in a fresh interpreter, so that no
package is imported beforehand, and reports the file ``vehicle_fmu`` was imported from. It
instantiates as the master does (:mod:`cosim.master.pythonfmu_exit`): without that, some of
these processes abort at exit (SIGABRT, "corrupted double-linked list").
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from cosim.master.extraction import safe_temporary_folder
from cosim.paths import REPO_ROOT
from cosim.study.fmus import project_fmus

CHOOSER = REPO_ROOT / "fmus" / "python"

_PROBE = """
import json, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from cosim.master.pythonfmu_exit import instantiating
unzip = sys.argv[1]
md = read_model_description(unzip + "/modelDescription.xml")
fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
with instantiating(fmu, md.generationTool):  # as the master does; no physics imported
    fmu.instantiate()
print(json.dumps({name: sys.modules[name].__file__ for name in ("vehicle_fmu", "bridge_fmu")
                  if name in sys.modules}))
fmu.freeInstance()
"""


def _imported_from(unzip: Path) -> dict[str, str]:
    out = subprocess.run([sys.executable, "-c", _PROBE, str(unzip)], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, (out.returncode, out.stdout, out.stderr[-4000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def fmus() -> tuple[Path, Path]:
    return project_fmus(80)


@pytest.fixture
def unzip() -> Iterator[Path]:
    """A fresh folder to extract into, outside pytest's temporary folder when that one's
    path has characters pythonfmu cannot load from ('#', '%', non-ASCII)."""
    folder = safe_temporary_folder(prefix="cosim-packages-")
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def test_digest_ignores_caches_and_slave_modules_but_not_content(tmp_path: Path) -> None:
    sys.path.insert(0, str(CHOOSER))
    try:
        from cosim_fmu_packages import package_digest
    finally:
        sys.path.remove(str(CHOOSER))
    pkg = tmp_path / "pkg"
    (pkg / "data").mkdir(parents=True)
    (pkg / "__init__.py").write_text("x = 1\n")
    (pkg / "data" / "a.toml").write_text("a = 1\n")
    base = package_digest(pkg)
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "m.nbi").write_bytes(b"cache")
    (pkg / "cosim_pkg_slave.py").write_text("slave\n")
    assert package_digest(pkg) == base
    (pkg / "data" / "a.toml").write_text("a = 2\n")
    assert package_digest(pkg) != base


@pytest.mark.parametrize("which", ["vehicle", "bridge"])
def test_identical_installed_packages_are_imported(fmus, unzip: Path, which: str) -> None:
    bridge, vehicle = fmus
    fmu = vehicle if which == "vehicle" else bridge
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(unzip)
    files = _imported_from(unzip)
    installed = REPO_ROOT / "vehicle_fmu" / "__init__.py"
    assert Path(files["vehicle_fmu"]).resolve() == installed.resolve()
    if which == "bridge":
        assert Path(files["bridge_fmu"]).resolve() == (REPO_ROOT / "bridge_fmu"
                                                        / "__init__.py").resolve()


def test_a_bundled_copy_that_differs_is_used(fmus, unzip: Path) -> None:
    _, vehicle = fmus
    with zipfile.ZipFile(vehicle) as archive:
        archive.extractall(unzip)
    changed = unzip / "resources" / "vehicle_fmu" / "__init__.py"
    changed.write_text(changed.read_text() + "\n# a different build\n")
    files = _imported_from(unzip)
    assert Path(files["vehicle_fmu"]).resolve() == changed.resolve()


_TWO_COPIES = """
import json, sys
from cosim.errors import SubsystemError
from cosim.master.coupling import CoupledSystem
from cosim.master.fmu import FmuSubsystem
out = {}
for name, path in (("first", sys.argv[1]), ("second", sys.argv[2])):
    sub = FmuSubsystem(path, name)
    CoupledSystem([sub], [], {})
    sub.setup(0.0, None, {})
    try:
        sub.initialize()
        out[name] = "initialised"
    except SubsystemError as exc:
        out[name] = str(exc)
    finally:
        sub.terminate()
print(json.dumps(out))
"""


def test_an_fmu_whose_physics_differs_from_the_copy_loaded_is_refused(fmus, tmp_path) -> None:
    """Python imports a package once per process, so a second vehicle FMU carrying another
    ``vehicle_fmu`` (here its car body 10 t heavier) would run the first one's model: its
    instance fails at initialisation and says why, in either order; an identical copy (the
    same FMU twice) initialises."""
    _, vehicle = fmus
    heavy = tmp_path / "vehicle_heavy.fmu"
    with zipfile.ZipFile(vehicle) as source, zipfile.ZipFile(heavy, "w") as copy:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "resources/vehicle_fmu/data/pioneer.toml":
                assert b"42400.0" in data
                data = data.replace(b"42400.0", b"52400.0", 1)
            copy.writestr(item, data)
    for first, second in ((vehicle, heavy), (heavy, vehicle), (vehicle, vehicle)):
        done = subprocess.run([sys.executable, "-c", _TWO_COPIES, str(first), str(second)],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        got = json.loads(done.stdout.strip().splitlines()[-1])
        assert got["first"] == "initialised"
        if first == second:
            assert got["second"] == "initialised"
        else:
            assert "already runs another copy of 'vehicle_fmu'" in got["second"]
            assert "run this FMU in a process of its own" in got["second"]
