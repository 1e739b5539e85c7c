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
    file (``train.vehicle`` ending in ``.toml``; it places the train in every case), and in
    a case with vehicles the vehicle FMU and its mapping file (``train.vehicle_fmu``,
    ``train.vehicle_mapping``; ``vehicle_fmu`` as located).

    The files must exist (the run has read them, or is about to); errors are those of
    locating them.
    """
    from cosim.study.fmus import vehicle_fmu_candidates

    sc = plan.scenario
    files: dict[str, Path] = {}
    eq = sc.earthquake
    if plan.earthquake and eq.record == "files":
        for i, name in enumerate(eq.files):
            files[f"earthquake.files[{i}]"] = resolve_record_path(name, base_dir)
    train = sc.train
    with_vehicles = plan.n_vehicles > 0
    for key, name in (("train.vehicle", train.vehicle if train.vehicle.endswith(".toml")
                       else None),
                      ("train.vehicle_mapping", train.vehicle_mapping if with_vehicles
                       else None)):
        if name is not None:
            found = [p for p in vehicle_fmu_candidates(name, base_dir) if p.is_file()]
            if found:
                files[key] = found[0]
    if vehicle_fmu is not None and with_vehicles:
        files["train.vehicle_fmu"] = vehicle_fmu.path
    return files
