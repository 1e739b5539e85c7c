"""Build the C vertical-plane vehicle FMU (``fmus/vehicle_c``) with the system C compiler.

The variable table below is the single source of the FMU's variable layout: it writes both
the value-reference header ``vehicle_c_vrs.h`` compiled into the library and the
``modelDescription.xml``. The FMU is compiled against the FMI 2.0 headers FMPy ships
(``fmpy/c-code``).

Parameter defaults: the ``pioneer`` set of ``vehicle_fmu/data/pioneer.toml`` (Antolín et al.
2013 motor car M). That file gives the vertical suspension per axle box (primary) and per
bogie side (secondary); the C model lumps both sides, so its values per wheelset and per bogie
are twice those.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import uuid
import zipfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import fmpy

from cosim.errors import ConfigurationError
from cosim.fmu_build.model_description import FmuVariable, model_description_xml
from cosim.interface.variables import WHEELS_PER_VEHICLE, vehicle_parameters, wheel_name
from cosim.paths import FMU_SOURCES

__all__ = ["C_VEHICLE_PARAMETERS", "build_c_vehicle", "c_vehicle_parameters", "c_vehicle_variables"]

MODEL_IDENTIFIER = "vehicle_c"
SOURCE = FMU_SOURCES / "vehicle_c" / "vehicle_c.c"

C_VEHICLE_PARAMETERS: tuple[tuple[str, float, str, str], ...] = (
    ("mass_body", 42400.0, "kg", "car-body mass"),
    ("inertia_body", 1.0644e6, "kg.m2", "car-body pitch inertia"),
    ("mass_bogie", 3400.0, "kg", "bogie-frame mass"),
    ("inertia_bogie", 7200.0, "kg.m2", "bogie-frame pitch inertia"),
    ("mass_wheelset", 2200.0, "kg", "wheelset mass"),
    ("k_primary", 2.08e6, "N/m", "vertical primary stiffness per wheelset (both boxes)"),
    ("c_primary", 6.0e4, "N.s/m", "vertical primary damping per wheelset (both boxes)"),
    ("k_secondary", 8.0e5, "N/m", "vertical secondary stiffness per bogie (both sides)"),
    ("c_secondary", 6.6e4, "N.s/m", "vertical secondary damping per bogie (both sides)"),
    ("bogie_semi_spacing", 9.0, "m", "half the distance between the bogie centres"),
    ("semi_wheelbase", 1.25, "m", "half the distance between the wheelsets of a bogie"),
    ("contact_half_gauge", 0.75, "m", "half the lateral distance between contact points"),
    ("speed", 33.33, "m/s", "running speed (constant)"),
    ("front_overhang", 2.25, "m", "distance from the vehicle's front end to the front wheelset"),
    ("s_front0", 0.0, "m", "arc length of the vehicle's front end at t = 0, from the bridge start"),
    ("bridge_length", 207.0, "m", "arc length of the track on the bridge"),
    ("gravity", 9.81, "m/s2", "acceleration of gravity"),
)
"""(name, default, unit, description) of the Real parameters, in value-reference order."""

_RAIL = (("uy", "m"), ("uz", "m"), ("vy", "m/s"), ("vz", "m/s"), ("ay", "m/s2"), ("az", "m/s2"))
_WHEEL_OUT = (("s", "m"), ("v", "m/s"), ("y", "m"), ("Fx", "N"), ("Fy", "N"), ("Fz", "N"))
_MONITORS = (("body.z", "m", "car-body bounce at its centre"),
             ("body.az", "m/s2", "car-body vertical acceleration at its centre"))

NameMap = Callable[[str], str]

_STUDY_PARAMETERS = frozenset(v.name for v in vehicle_parameters())
"""The parameters a study sets (``docs/interface.md`` §2.1), renamed by ``names``."""

_POSITIONS = frozenset({"s_front0", "bridge_length"})
"""The parameters declared in ``length_unit``."""

_LENGTH_SCALE = {"m": 1.0, "mm": 1.0e-3}
"""Metres per unit of the position parameters (compiled in)."""


def c_vehicle_variables(names: NameMap | None = None, force_unit: str = "N",
                        length_unit: str = "m") -> list[FmuVariable]:
    """Return the C FMU's variable table.

    Parameters
    ----------
    names
        Renames interface variables and the parameters a study sets (a third-party
        naming); identity when ``None``.
    force_unit
        Unit of the force outputs, ``"N"`` or ``"kN"`` (compiled in as a scale factor).
    length_unit
        Unit of the parameters ``s_front0`` and ``bridge_length``, ``"m"`` or ``"mm"``
        (compiled in as a scale factor; their defaults converted).
    """
    rename = names or (lambda n: n)
    out: list[FmuVariable] = []
    vr = 0
    for name, default, unit, text in C_VEHICLE_PARAMETERS:
        if name in _POSITIONS:
            default, unit = default / _LENGTH_SCALE[length_unit], length_unit
        out.append(FmuVariable(rename(name) if name in _STUDY_PARAMETERS else name, "Real",
                               "parameter", "fixed", vr, default, unit, text))
        vr += 1
    for k in range(1, WHEELS_PER_VEHICLE + 1):
        for q, unit in _RAIL:
            n = rename(wheel_name(k, q))
            out.append(FmuVariable(n, "Real", "input", "continuous", vr, 0.0, unit))
            vr += 1
    for q in ("a_east", "a_north", "a_up"):
        n = rename(f"ground.{q}")
        out.append(FmuVariable(n, "Real", "input", "continuous", vr, 0.0, "m/s2"))
        vr += 1
    for k in range(1, WHEELS_PER_VEHICLE + 1):
        for q, unit in _WHEEL_OUT:
            unit = force_unit if unit == "N" else unit
            out.append(FmuVariable(rename(wheel_name(k, q)), "Real", "output", "continuous",
                                   vr, None, unit))
            vr += 1
    for name, unit, text in _MONITORS:
        out.append(FmuVariable(name, "Real", "output", "continuous", vr, None, unit, text))
        vr += 1
    out.append(FmuVariable(rename("track"), "Integer", "parameter", "fixed", 0, 1, None,
                           "index j of the track the vehicle runs on"))
    for k in range(1, WHEELS_PER_VEHICLE + 1):
        out.append(FmuVariable(rename(wheel_name(k, "track")), "Integer", "output", "discrete",
                               k, None))
    for k in range(1, WHEELS_PER_VEHICLE + 1):
        out.append(FmuVariable(rename(wheel_name(k, "on_bridge")), "Boolean", "output",
                               "discrete", k - 1, None))
    return out


def _header(variables: list[FmuVariable], guid: str, force_unit: str, length_unit: str
            ) -> str:
    n_par = len(C_VEHICLE_PARAMETERS)
    wheel_in = n_par
    ground = wheel_in + 6 * WHEELS_PER_VEHICLE
    wheel_out = ground + 3
    monitors = wheel_out + 6 * WHEELS_PER_VEHICLE
    n_real = sum(v.type == "Real" for v in variables)
    lines = [
        "/* Value references of the vehicle_c FMU: written by cosim.fmu_build.c_vehicle. */",
        "#ifndef VEHICLE_C_VRS_H", "#define VEHICLE_C_VRS_H",
        f'#define MODEL_GUID "{guid}"',
        f"#define N_REAL {n_real}",
        f"#define N_INTEGER {1 + WHEELS_PER_VEHICLE}",
        f"#define N_BOOLEAN {WHEELS_PER_VEHICLE}",
        f"#define N_REAL_PARAMETERS {n_par}",
    ]
    lines += [f"#define VR_{name.upper()} {vr}"
              for vr, (name, *_rest) in enumerate(C_VEHICLE_PARAMETERS)]
    lines += [
        f"#define VR_WHEEL_IN(k, q) ({wheel_in} + 6 * ((k) - 1) + (q))",
        f"#define VR_GROUND_A_EAST {ground}",
        f"#define VR_GROUND_A_NORTH {ground + 1}",
        f"#define VR_GROUND_A_UP {ground + 2}",
        f"#define VR_WHEEL_OUT(k, q) ({wheel_out} + 6 * ((k) - 1) + (q))",
        f"#define VR_FIRST_REAL_OUTPUT {wheel_out}",
        f"#define VR_BODY_Z {monitors}",
        f"#define VR_BODY_AZ {monitors + 1}",
        "#define VR_TRACK 0",
        "#define VR_WHEEL_TRACK(k) (k)",
        "#define VR_WHEEL_ON_BRIDGE(k) ((k) - 1)",
        f"#define FORCE_OUTPUT_SCALE {1e-3 if force_unit == 'kN' else 1.0!r}",
        f"#define LENGTH_PARAMETER_SCALE {_LENGTH_SCALE[length_unit]!r}",
        "#define TRACK_DEFAULT 1",
        "#define REAL_DEFAULTS { "
        + ", ".join(f"{{{v.value_reference}, {v.start!r}}}" for v in variables[:n_par])
        + " }",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def _dependencies(rename: NameMap) -> Callable[[str], list[str] | None]:
    """Positions, speeds, lateral positions, track and on_bridge depend on no input."""
    prescribed = {rename(wheel_name(k, q)) for k in range(1, WHEELS_PER_VEHICLE + 1)
                  for q in ("s", "v", "y", "track", "on_bridge", "Fx", "Fy")}
    return lambda name: [] if name in prescribed else None


def build_c_vehicle(
    out: Path,
    names: NameMap | None = None,
    force_unit: str = "N",
    edit_variables: Callable[[list[FmuVariable]], list[FmuVariable]] | None = None,
    compiler: str = "gcc",
    length_unit: str = "m",
) -> Path:
    """Compile the C vehicle FMU and write it to ``out`` (a ``.fmu`` path).

    Parameters
    ----------
    out
        The FMU file to write (its folder is created).
    names, force_unit, length_unit
        See :func:`c_vehicle_variables` (the third-party variants used in tests).
    edit_variables
        Changes the variable table before the model description is written (tests of
        mismatched FMUs); the compiled layout is not affected.
    compiler
        The C compiler.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    ConfigurationError
        If the compiler is missing or compilation fails.
    """
    if force_unit not in ("N", "kN"):
        raise ConfigurationError([f"force unit {force_unit!r} is not N or kN"], "vehicle_c")
    if length_unit not in _LENGTH_SCALE:
        raise ConfigurationError([f"length unit {length_unit!r} is not one of "
                                  f"{', '.join(_LENGTH_SCALE)}"], "vehicle_c")
    if shutil.which(compiler) is None:
        raise ConfigurationError([f"C compiler {compiler!r} not found"], "vehicle_c")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    guid = "{" + str(uuid.uuid4()) + "}"
    variables = c_vehicle_variables(names, force_unit, length_unit)
    rename = names or (lambda n: n)
    with tempfile.TemporaryDirectory(prefix="cosim_vehicle_c_") as tmp:
        tmp_path = Path(tmp)
        (tmp_path / "vehicle_c_vrs.h").write_text(_header(variables, guid, force_unit, length_unit))
        library = tmp_path / f"{MODEL_IDENTIFIER}.so"
        headers = Path(fmpy.__file__).parent / "c-code"
        command = [compiler, "-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra",
                   "-fvisibility=hidden", f"-I{headers}", f"-I{tmp_path}", str(SOURCE),
                   "-o", str(library), "-lm"]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise ConfigurationError([result.stderr.strip()], f"compiling {SOURCE}")
        if edit_variables is not None:
            variables = edit_variables([replace(v) for v in variables])
        xml = model_description_xml(
            "vehicle_c", MODEL_IDENTIFIER, guid, variables, _dependencies(rename),
            description="Vertical-plane railway vehicle (car body, two bogies, four wheelsets "
            "in rigid contact); contact interface of docs/interface.md, lateral forces zero",
            capabilities={"canGetAndSetFMUstate": True, "canSerializeFMUstate": True},
        )
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", xml)
            zf.write(library, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
            zf.write(SOURCE, f"sources/{SOURCE.name}")
            zf.write(tmp_path / "vehicle_c_vrs.h", "sources/vehicle_c_vrs.h")
    return out


def c_vehicle_parameters(params) -> dict[str, float]:
    """Parameters of the C FMU for the vertical-plane part of a 3D vehicle parameter set.

    Parameters
    ----------
    params : vehicle_fmu.parameters.VehicleParameters
        Masses, pitch inertias and suspensions (primary per axle box, secondary per bogie
        side) of the 3D vehicle.

    Returns
    -------
    dict
        C FMU parameter name -> value: the two sides lumped (twice the per-side values),
        the front overhang from the car-body length.
    """
    return {
        "mass_body": params.car_mass,
        "inertia_body": params.car_inertia_y,
        "mass_bogie": params.bogie_mass,
        "inertia_bogie": params.bogie_inertia_y,
        "mass_wheelset": params.wheelset_mass,
        "k_primary": 2.0 * params.primary_kz,
        "c_primary": 2.0 * params.primary_cz,
        "k_secondary": 2.0 * params.secondary_kz,
        "c_secondary": 2.0 * params.secondary_cz,
        "bogie_semi_spacing": params.bogie_semi_spacing,
        "semi_wheelbase": params.semi_wheelbase,
        "contact_half_gauge": params.contact_semi_spacing,
        "front_overhang": 0.5 * params.vehicle_length - params.bogie_semi_spacing
        - params.semi_wheelbase,
    }
