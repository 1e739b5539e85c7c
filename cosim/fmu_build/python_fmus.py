"""Build the pythonfmu bridge and vehicle FMUs with their physics packages bundled.

Each FMU carries, in ``resources/``, its slave module (unique name: ``cosim_bridge_slave``,
``cosim_vehicle_slave``), the physics packages it imports (``bridge_fmu``, ``vehicle_fmu``),
``cosim_fmu_packages.py`` (which of those copies a slave imports, see that module)
and, for the bridge, ``cosim_bridge_structure.toml`` holding the structural parameter
``n_contacts``: each instance reads it from its own resources folder, so bridge FMUs of
different slot counts can share a process. The modelDescription is completed afterwards
(units, output dependencies, InitialUnknowns, rollback flags).
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

from pythonfmu import FmuBuilder

from cosim.fmu_build.model_description import (
    Dependencies,
    complete_model_description,
    rewrite_fmu_model_description,
)
from cosim.interface.variables import (
    WHEELS_PER_VEHICLE,
    bridge_variables,
    vehicle_variables,
    wheel_name,
)
from cosim.paths import REPO_ROOT

__all__ = ["PACKAGE_CHOOSER", "STRUCTURE_FILE", "build_bridge_fmu", "build_vehicle_fmu"]

PACKAGE_CHOOSER = REPO_ROOT / "fmus" / "python" / "cosim_fmu_packages.py"
"""Module bundled beside each slave: it imports an installed copy of the physics packages
when that is identical to the bundled one, so that their compiled kernels' cache persists."""

STRUCTURE_FILE = "cosim_bridge_structure.toml"
"""Resources file of the bridge FMU with its slot count (``n_contacts = N``)."""

BRIDGE_SLAVE = REPO_ROOT / "bridge_fmu" / "cosim_bridge_slave.py"
VEHICLE_SLAVE = REPO_ROOT / "vehicle_fmu" / "cosim_vehicle_slave.py"
_PACKAGES = {"bridge_fmu": REPO_ROOT / "bridge_fmu", "vehicle_fmu": REPO_ROOT / "vehicle_fmu"}

_CAPABILITIES = {
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
    "canHandleVariableCommunicationStepSize": True,
}

PARAMETER_UNITS: dict[str, str] = {
    # vehicle
    "speed": "m/s", "s_front0": "m", "vehicle_spacing": "m", "friction": "1",
    "conicity": "1", "creep_scale": "1", "radius": "m", "cant": "rad", "track_offset": "m",
    "approach_length": "m", "bridge_length": "m", "line_length": "m",
    "azimuth_bridge_start": "rad",
    "body.z": "m", "body.az": "m/s2",
    # bridge
    "modal_cutoff": "Hz", "damping_ratio": "1", "damping_f1": "Hz", "damping_f2": "Hz",
    "azimuth0": "rad",
}
"""Units of the slaves' Real parameters and of the vehicle's car-body monitors ``body.*``
(the interface variables, the floor accelerations and wheelset positions among them, carry
their own)."""


def _copy_package(src: Path, dst: Path) -> Path:
    """Copy a package without caches and slave modules of the other FMU."""
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc",
                                                             "cosim_*_slave.py"))
    return dst


def _build(script: Path, out: Path, packages: list[str], extra: dict[str, str],
           units: dict[str, str], dependencies: Dependencies) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosim_fmu_src_") as tmp:
        tmp_path = Path(tmp)
        project = [_copy_package(_PACKAGES[p], tmp_path / p) for p in packages]
        project.append(Path(shutil.copy(PACKAGE_CHOOSER, tmp_path / PACKAGE_CHOOSER.name)))
        for name, text in extra.items():
            (tmp_path / name).write_text(text)
            project.append(tmp_path / name)
        saved_path = list(sys.path)
        try:
            built = FmuBuilder.build_FMU(script, dest=tmp_path / "out", project_files=project,
                                         **_CAPABILITIES)
        finally:
            sys.path[:] = saved_path
            sys.modules.pop(script.stem, None)
        shutil.move(str(built), out)

    def edit(xml: bytes) -> bytes:
        return complete_model_description(xml, units, dependencies, _CAPABILITIES)

    rewrite_fmu_model_description(out, edit)
    return out


def build_bridge_fmu(out: Path, n_contacts: int = 80) -> Path:
    """Build ``bridge.fmu`` with ``n_contacts`` contact slots.

    Outputs depend on every input (the deck couples all contact points), which an omitted
    ``dependencies`` attribute states.
    """
    units = {v.name: v.unit for v in bridge_variables(n_contacts) if v.unit}
    units.update(PARAMETER_UNITS)
    return _build(BRIDGE_SLAVE, out, ["bridge_fmu", "vehicle_fmu"],
                  {STRUCTURE_FILE: f"n_contacts = {int(n_contacts)}\n"}, units,
                  lambda name: None)


def build_vehicle_fmu(out: Path) -> Path:
    """Build ``vehicle.fmu``.

    The prescribed running kinematics (``s``, ``v``, ``y``, ``track``, ``on_bridge``) depend
    on no input; the forces depend on all inputs.
    """
    units = {v.name: v.unit for v in vehicle_variables() if v.unit}
    units.update(PARAMETER_UNITS)
    prescribed = {wheel_name(k, q) for k in range(1, WHEELS_PER_VEHICLE + 1)
                  for q in ("s", "v", "track", "on_bridge")}
    return _build(VEHICLE_SLAVE, out, ["vehicle_fmu"], {}, units,
                  lambda name: [] if name in prescribed else None)
