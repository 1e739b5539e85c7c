"""The project's FMUs for a run: built when missing or out of date, String parameters set.

The bridge FMU needs one contact slot per wheel of the train; the default build has 80
(ten vehicles). A longer train gets its own build in ``fmus/build/slots_<N>/``. Builds are
serialised by a lock file in the build folder, so parallel runs can share it.
"""

from __future__ import annotations

import ctypes
import fcntl
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from fmpy.model_description import ModelDescription

from cosim.errors import ConfigurationError
from cosim.interface import InterfaceMapping, check_fmu, vehicle_parameters, vehicle_variables
from cosim.master.aliases import VariableAlias
from cosim.master.fmu import FmuSubsystem
from cosim.paths import DEFAULT_FMU_DIR
from cosim.scenario.config import TrainSection

log = logging.getLogger(__name__)

DEFAULT_SLOTS = 80
"""Contact slots of the bridge FMU of the default build (``cosim build-fmus``)."""


def project_fmus(n_wheels: int) -> tuple[Path, Path]:
    """Paths of (bridge.fmu, vehicle.fmu) with at least ``n_wheels`` contact slots, built
    (or rebuilt after a source change) by :func:`cosim.fmu_build.build_all.build_all`."""
    slots = max(DEFAULT_SLOTS, n_wheels)
    folder = DEFAULT_FMU_DIR if slots == DEFAULT_SLOTS else DEFAULT_FMU_DIR / f"slots_{slots}"
    folder.mkdir(parents=True, exist_ok=True)
    # The builders are loaded here, not with the module: a worker process that runs these
    # FMUs (cosim.master.remote) imports this module and never builds.
    from cosim.fmu_build.build_all import build_all

    # Runs in parallel processes must not rebuild the same files at once.
    with open(folder / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            reports = build_all(folder, n_contacts=slots)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    for report in reports:
        if report.rebuilt:
            log.info("built %s", report.path)
    return folder / "bridge.fmu", folder / "vehicle.fmu"


STUDY_PARAMETERS = tuple(v.name for v in vehicle_parameters())
"""The parameters a study sets on a vehicle FMU given by ``train.vehicle_fmu``, each only when
the FMU declares it (``docs/interface.md`` §2.1, :func:`cosim.interface.vehicle_parameters`:
their types and units, checked with the rest of the interface); the FMU's other parameters
keep their start values."""


def vehicle_fmu_candidates(name: str, base_dir: str | Path | None) -> list[Path]:
    """Where ``train.vehicle_fmu = name`` (or ``train.vehicle_mapping``) is looked for, in
    order: as given (``~`` expanded), then relative to ``base_dir`` (the scenario file's
    folder) for a relative name."""
    given = Path(name).expanduser()
    if given.is_absolute() or base_dir is None:
        return [given]
    return [given, Path(base_dir) / given]


def found_candidate(name: str, base_dir: str | Path | None) -> Path | None:
    """The first of :func:`vehicle_fmu_candidates` that is a file (as found: a link stays a
    link), or None."""
    return next((p for p in vehicle_fmu_candidates(name, base_dir) if p.is_file()), None)


def _located(key: str, name: str, base_dir: str | Path | None) -> Path:
    path = found_candidate(name, base_dir)
    if path is None:
        tried = ", ".join(str(p) for p in vehicle_fmu_candidates(name, base_dir))
        raise ConfigurationError([f"{key}: no such file {name!r} (tried {tried})"], "scenario")
    return path.resolve()


@dataclass(frozen=True)
class VehicleFmu:
    """The vehicle FMU of ``train.vehicle_fmu``, checked against the contact interface.

    Attributes
    ----------
    path
        The FMU file (absolute).
    model_description
        Its model description.
    mapping
        How its variables stand for the interface's (``train.vehicle_mapping``; empty: the
        interface's own names and units).
    """

    path: Path
    model_description: ModelDescription
    mapping: InterfaceMapping

    def declares(self, interface_name: str, causality: str) -> bool:
        """Whether the FMU has the interface variable (its mapped name) with ``causality``."""
        fmu_name = self.mapping.fmu_name(interface_name)
        return any(v.name == fmu_name and v.causality == causality
                   for v in self.model_description.modelVariables)

    def study_parameters(self) -> set[str]:
        """The interface names of the :data:`STUDY_PARAMETERS` it declares as parameters
        (under their mapped names)."""
        return {name for name in STUDY_PARAMETERS if self.declares(name, "parameter")}

    def aliases(self) -> dict[str, VariableAlias]:
        """What a master subsystem of it presents under interface names
        (:meth:`~cosim.master.fmu.FmuSubsystem.present_as`)."""
        return self.mapping.aliases(vehicle_variables())


def third_party_vehicle(train: TrainSection, base_dir: str | Path | None) -> VehicleFmu:
    """The vehicle FMU of ``train.vehicle_fmu`` with the mapping of
    ``train.vehicle_mapping``: located (:func:`vehicle_fmu_candidates`) and checked against
    the contact interface through the mapping.

    Raises
    ------
    ConfigurationError
        No such file, a malformed mapping file, or every way the FMU departs from the
        interface (a parameter of :data:`STUDY_PARAMETERS` of another type, or in another
        unit that the mapping does not convert, among them); naming the key.
    """
    path = _located("train.vehicle_fmu", train.vehicle_fmu, base_dir)
    mapping = InterfaceMapping()
    if train.vehicle_mapping is not None:
        mapping_file = _located("train.vehicle_mapping", train.vehicle_mapping, base_dir)
        try:
            mapping = InterfaceMapping.load(mapping_file)
        except ConfigurationError as exc:
            raise ConfigurationError(exc.problems, f"train.vehicle_mapping {mapping_file}: "
                                     "not a mapping file") from None
    through = "" if train.vehicle_mapping is None else " through train.vehicle_mapping"
    context = f"train.vehicle_fmu {path}: not a conforming vehicle FMU{through}"
    try:
        md = check_fmu(path, "vehicle", mapping)
    except ConfigurationError as exc:
        raise ConfigurationError(exc.problems, context) from None
    return VehicleFmu(path, md, mapping)


def wheelset_span(vehicle: VehicleFmu) -> tuple[float, float] | None:
    """(front end → first wheel, front end → last wheel) [m] of a vehicle FMU of
    ``train.vehicle_fmu``, read from its ``wheel[k].s`` (through its mapping) after
    initialising one instance with ``s_front0 = 0`` (``docs/interface.md`` §2.1: the wheels
    then sit at s = −offset); ``None`` when the FMU does not declare ``s_front0``.

    Raises
    ------
    cosim.errors.SubsystemError
        The FMU fails to instantiate or initialise.
    """
    if "s_front0" not in vehicle.study_parameters():
        return None
    from cosim.interface.connected_fmu import InterfaceFMU  # FMPy: here, when needed

    probe = InterfaceFMU(vehicle.path, "vehicle", "vehicle_geometry", vehicle.mapping,
                         parameters={"s_front0": 0.0})
    try:
        s = probe.get_array([f"wheel[{k}].s" for k in range(1, 9)])
    finally:
        probe.close()
    return float(-s.max()), float(-s.min())


class ParameterisedFmu(FmuSubsystem):
    """An :class:`~cosim.master.fmu.FmuSubsystem` that also sets String parameters (which
    the master's start values, Real/Integer/Boolean, do not carry) before initialisation.

    Parameters
    ----------
    path, name
        FMU file and instance name.
    strings
        String parameter values by variable name.
    """

    def __init__(self, path: str | Path, name: str, strings: Mapping[str, str]) -> None:
        super().__init__(path, name)
        by_name = {v.name: v for v in self.model_description.modelVariables}
        unknown = [k for k in strings if k not in by_name or by_name[k].type != "String"]
        if unknown:
            raise ValueError(f"{name}: no String parameters {unknown} in {path}")
        self._strings = {by_name[k].valueReference: str(v) for k, v in strings.items()}

    def _apply_start_values(self, start_values: Mapping[str, float | int | bool]) -> None:
        super()._apply_start_values(start_values)
        if not self._strings:
            return
        vrs = (ctypes.c_uint * len(self._strings))(*self._strings)
        values = (ctypes.c_char_p * len(self._strings))(
            *[v.encode("utf-8") for v in self._strings.values()])
        self._check("fmi2SetString",
                    self._function("fmi2SetString")(self._c, vrs, len(self._strings), values))
