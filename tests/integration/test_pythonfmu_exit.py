"""The use-after-free at process exit in the library of pythonfmu FMUs, and the master's
release of it (:mod:`cosim.master.pythonfmu_exit`), seen by valgrind.

Each case runs a fresh interpreter under valgrind that loads the vehicle FMU and exits. The
control loads it with plain FMPy: valgrind must report the invalid read in
``finalizePythonInterpreter`` at exit, which shows that the check sees the defect. With the
master's ``FmuSubsystem`` no invalid access in the FMU's library may be left. Neither run
leaves initialisation mode: the vehicle's compiled kernels, whose cache does not match the
processor valgrind emulates, would be compiled again under valgrind. The two runs (20–50 s
each) run at once. That ``InterfaceFMU`` and ``FmuSubsystem`` release the guard is checked
in process.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from fmu_support import vehicle_fmu

from cosim.interface.connected_fmu import InterfaceFMU
from cosim.master import pythonfmu_exit
from cosim.master.fmu import FmuSubsystem
from cosim.master.subsystem import IOBinding

pytestmark = pytest.mark.skipif(shutil.which("valgrind") is None,
                                reason="valgrind is not installed")

_PLAIN_FMPY = """
import shutil
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from cosim.master.extraction import safe_temporary_folder
path = sys.argv[1]
md = read_model_description(path)
unzip = extract(path, unzipdir=str(safe_temporary_folder()))
fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plain")
fmu.instantiate()
fmu.freeInstance()
shutil.rmtree(unzip)
print("done")
"""

_MASTER = """
import sys
from cosim.master.fmu import FmuSubsystem
from cosim.master.subsystem import IOBinding
sub = FmuSubsystem(sys.argv[1], "veh")
sub.bind(IOBinding.empty(), IOBinding.empty())
sub.setup(0.0, None, {})
sub.terminate()
print("done")
"""

_ERROR_START = re.compile(r"^==\d+== (Invalid (read|write|free)|Mismatched free)")
_BLOCK_END = re.compile(r"^==\d+== ?$")


def _library_errors(log: str) -> list[str]:
    """valgrind's reports of invalid memory accesses whose stack runs through an FMU's
    library (``binaries/linux64/``), each as its text (a report ends at an empty line)."""
    blocks, block = [], None
    for line in log.splitlines():
        if block is None:
            if _ERROR_START.match(line):
                block = [line]
        elif _BLOCK_END.match(line):
            blocks.append("\n".join(block))
            block = None
        else:
            block.append(line)
    return [b for b in blocks if "binaries/linux64/" in b]


def _start(script: str, fmu: Path, log: Path) -> subprocess.Popen:
    # valgrind needs a writable TMPDIR; Python's choice is one (it falls back to /tmp)
    return subprocess.Popen(
        ["valgrind", "--undef-value-errors=no", f"--log-file={log}", sys.executable, "-c",
         script, str(fmu)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "TMPDIR": tempfile.gettempdir()})


def test_master_instantiation_leaves_no_use_after_free_at_exit(tmp_path: Path) -> None:
    fmu = vehicle_fmu()
    logs = {"plain": tmp_path / "plain.log", "master": tmp_path / "master.log"}
    runs = {"plain": _start(_PLAIN_FMPY, fmu, logs["plain"]),
            "master": _start(_MASTER, fmu, logs["master"])}
    results = {name: run.communicate(timeout=600) for name, run in runs.items()}
    for name, run in runs.items():
        out, err = results[name]
        assert run.returncode == 0 and out.strip().endswith("done"), (name, out, err[-3000:])
    plain = _library_errors(logs["plain"].read_text())
    assert any(pythonfmu_exit.GUARD_RELEASE_SYMBOL in block for block in plain), plain
    assert _library_errors(logs["master"].read_text()) == []


@pytest.mark.parametrize("through", ["FmuSubsystem", "InterfaceFMU"])
def test_each_instantiation_releases_the_guard(monkeypatch, through: str) -> None:
    released = []
    release = pythonfmu_exit.release_interpreter_guard

    def recorded(slave, generation_tool):
        released.append(release(slave, generation_tool))
        return released[-1]

    monkeypatch.setattr(pythonfmu_exit, "release_interpreter_guard", recorded)
    if through == "FmuSubsystem":
        sub = FmuSubsystem(vehicle_fmu(), "veh")
        sub.bind(IOBinding.empty(), IOBinding.empty())
        sub.setup(0.0, None, {})
        sub.terminate()
    else:
        InterfaceFMU(vehicle_fmu(), "vehicle", "veh").close()
    assert released == [True]


def test_the_release_is_for_pythonfmu_libraries_only() -> None:
    """Other tools' FMUs are not touched, nor libraries without the function."""

    class Library:
        def __init__(self) -> None:
            self.calls = 0

        @property
        def finalizePythonInterpreter(self):
            library = self

            class Function:
                argtypes = restype = None

                def __call__(self) -> None:
                    library.calls += 1
            return Function()

    class Slave:
        def __init__(self, dll) -> None:
            self.dll = dll

    library = Library()
    assert not pythonfmu_exit.release_interpreter_guard(Slave(library), "Dymola 2024")
    assert not pythonfmu_exit.release_interpreter_guard(Slave(library), None)
    assert library.calls == 0
    assert pythonfmu_exit.release_interpreter_guard(Slave(library), "PythonFMU 0.7.0")
    assert library.calls == 1
    assert not pythonfmu_exit.release_interpreter_guard(Slave(object()), "PythonFMU 0.7.0")
    assert not pythonfmu_exit.release_interpreter_guard(object(), "PythonFMU 0.7.0")
    with pytest.raises(RuntimeError), pythonfmu_exit.instantiating(Slave(library),
                                                                   "PythonFMU 0.7.0"):
        raise RuntimeError("fmi2Instantiate failed")
    assert library.calls == 2  # released after a failed instantiation too
