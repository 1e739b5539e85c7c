"""The files a run of a plan reads, by the scenario key that names them (recorded in its run
file with their digests, :mod:`cosim.input_record`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from cosim.ground_motion.builder import resolve_record_path
from cosim.study.setup import RunPlan

if TYPE_CHECKING:
    from cosim.study.fmus import VehicleFmu

__all__ = ["run_input_files"]


def run_input_files(plan: RunPlan, base_dir: str | Path | None,
                    vehicle_fmu: VehicleFmu | None) -> dict[str, Path]:
    """The files the run of ``plan`` reads, found as the run finds them: the record files
    of a case with an earthquake from files (``earthquake.files[i]``), the vehicle parameter
    file (``train.vehicle`` ending in ``.toml``, the name ``plan`` read it by: it places the
    train in every case), and in a case with vehicles the vehicle FMU and its mapping file
    (``train.vehicle_fmu``, ``train.vehicle_mapping``; ``vehicle_fmu`` as located, the mapping
    file where :func:`~cosim.study.fmus.third_party_vehicle` looks for it).

    The record files must exist (the run has read them, or is about to); errors are those
    of locating them.
    """
    sc = plan.scenario
    files: dict[str, Path] = {}
    eq = sc.earthquake
    if plan.earthquake and eq.record == "files":
        for i, name in enumerate(eq.files):
            files[f"earthquake.files[{i}]"] = resolve_record_path(name, base_dir)
    if sc.train.vehicle.endswith(".toml"):
        files["train.vehicle"] = Path(sc.train.vehicle)
    if vehicle_fmu is not None and plan.n_vehicles > 0:
        files["train.vehicle_fmu"] = vehicle_fmu.path
        if sc.train.vehicle_mapping is not None:
            from cosim.study.fmus import found_candidate

            mapping = found_candidate(sc.train.vehicle_mapping, base_dir)
            if mapping is not None:
                files["train.vehicle_mapping"] = mapping
    return files
