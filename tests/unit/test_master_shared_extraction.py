"""The instances of one FMU file share its checked model description and, unless the FMU
may be instantiated only once per process, one unzip folder (one loaded library): ten
vehicle FMUs are one extraction, not ten. The folder goes with its last instance."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.extraction import (
    acquire_unzip_folder,
    extract_fmu,
    inspect_fmu,
    release_unzip_folder,
)
from cosim.master.fmu import FmuSubsystem
from cosim.master.observers import MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.testing.cfmu import build_mass_spring_fmu


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("shared")
    return {"vehicle_c": build_c_vehicle(folder / "vehicle_c.fmu"),
            "mass_spring": build_mass_spring_fmu()}


def test_an_unchanged_file_is_inspected_once_and_a_rebuilt_one_again(fmus, tmp_path):
    path = tmp_path / "some.fmu"
    shutil.copy(fmus["vehicle_c"], path)
    first = inspect_fmu(path)
    assert inspect_fmu(path) is first
    shutil.copy(fmus["mass_spring"], path)  # another FMU under the same name
    again = inspect_fmu(path)
    assert again is not first
    assert again.model_description.modelName != first.model_description.modelName


def test_instances_share_one_folder_removed_with_the_last(fmus):
    a, b = (acquire_unzip_folder(fmus["vehicle_c"]) for _ in range(2))
    assert a == b and (a / "modelDescription.xml").is_file()
    release_unzip_folder(a)
    assert b.is_dir()
    release_unzip_folder(b)
    assert not b.exists()
    c = acquire_unzip_folder(fmus["vehicle_c"])  # a fresh extraction after the last
    assert c != a and c.is_dir()
    release_unzip_folder(c)


def test_a_folder_of_its_own_is_removed_on_release(fmus):
    own = extract_fmu(fmus["vehicle_c"])
    release_unzip_folder(own)
    assert not own.exists()


def _run(path: Path, starts: dict[str, float]) -> tuple[np.ndarray, list[Path]]:
    """Uncoupled mass–spring instances of one FMU from the positions ``starts``, 20 steps;
    the positions [m] (steps + 1, instances) and the unzip folders they used."""
    subs = [FmuSubsystem(path, name) for name in starts]
    system = CoupledSystem(subs, [], {n: {"x0": x0, "k_wall": 4.0} for n, x0 in starts.items()})
    recorder = MemoryRecorder()
    folders = []
    original = FmuSubsystem.initialize

    def noting(sub):  # the folder while the instance is alive
        folders.append(sub._unzip)
        original(sub)

    FmuSubsystem.initialize = noting
    try:
        Execution(system, make_scheme("jacobi", False), [recorder]).run(0.2, 0.01)
    finally:
        FmuSubsystem.initialize = original
    return np.column_stack([recorder.values(f"{n}.x") for n in starts]), folders


def test_instances_on_one_library_step_as_they_do_alone(fmus):
    """Three instances on one folder (one library) give, bit for bit, what each gives as
    the only instance: no state is shared. The folder is gone after the run."""
    starts = {"a": 1.0, "b": -2.0, "c": 0.5}
    together, folders = _run(fmus["mass_spring"], starts)
    assert len(set(folders)) == 1 and not folders[0].exists()
    for k, (name, x0) in enumerate(starts.items()):
        alone, _ = _run(fmus["mass_spring"], {name: x0})
        np.testing.assert_array_equal(together[:, k], alone[:, 0])
    assert np.ptp(together[:, 0]) > 0.05  # x = cos(2t) moves by 0.079 m in 0.2 s
