"""Load a system description by file type and instantiate its subsystems."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

from cosim.errors import ConfigurationError
from cosim.master.extraction import SUPPORTED_VERSIONS, fmi_release, inspect_fmu
from cosim.master.fmu import FmuSubsystem
from cosim.master.fmu3 import Fmu3Subsystem
from cosim.master.ssp_format import SspPackage, load_ssd
from cosim.master.subsystem import Subsystem
from cosim.master.system import SystemDescription
from cosim.master.toml_format import load_toml_system


def load_system(path: str | Path, resources: ExitStack) -> SystemDescription:
    """Read ``.toml``, ``.ssd`` or ``.ssp``; temporary folders are registered on ``resources``,
    and so, for an ``.ssp``, is the renaming of its extracted files in the configuration
    errors raised before ``resources`` closes (they name ``system.ssp!/resources/x.fmu``)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        return load_toml_system(path)
    if suffix == ".ssd":
        return load_ssd(path)
    if suffix == ".ssp":
        package = resources.enter_context(SspPackage(path))
        resources.enter_context(package.naming())  # errors name the archive's files
        return package.description
    raise ConfigurationError([f"unknown system file type {suffix!r} (.toml, .ssd or .ssp)"],
                             str(path))


def fmu_subsystem(path: str | Path, name: str, tolerate_warnings: bool = False
                  ) -> FmuSubsystem | Fmu3Subsystem:
    """The subsystem for the FMU at ``path``: :class:`FmuSubsystem` for FMI 2.0,
    :class:`Fmu3Subsystem` for FMI 3.0 (by the model description's ``fmiVersion``).

    Raises :class:`~cosim.master.extraction.FmuRefusedError` for an unusable FMU.
    """
    version = inspect_fmu(path, SUPPORTED_VERSIONS).model_description.fmiVersion
    kind = Fmu3Subsystem if fmi_release(version) == "3.0" else FmuSubsystem
    return kind(path, name, tolerate_warnings)


def instantiate_fmus(description: SystemDescription,
                     tolerate_warnings: bool = False) -> list[Subsystem]:
    """Create one FMU subsystem per component (checks every FMU, reports all refusals).

    FMI 2.0 and FMI 3.0 FMUs may be mixed (:func:`fmu_subsystem` picks the class).
    ``tolerate_warnings``: log fmi2Warning / fmi3Warning instead of stopping the run.
    """
    subsystems, problems = [], []
    for comp in description.components:
        try:
            subsystems.append(fmu_subsystem(comp.source, comp.name, tolerate_warnings))
        except Exception as exc:  # FmuRefusedError and unreadable files alike
            problems.append(f"component {comp.name}: {exc}")
    if problems:
        raise ConfigurationError(problems, description.name)
    return subsystems
