"""Build the C test FMUs of ``fmus/test_fmus/`` with the system C compiler.

The FMI 2.0 headers come from FMPy (``fmpy/c-code``). Built FMUs go to ``fmus/build/test_fmus``
(ignored by git) and are rebuilt only when the C source or the model description changes.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import fmpy

from cosim.paths import DEFAULT_FMU_DIR, FMU_SOURCES

MASS_SPRING_ID = "cosim_mass_spring"
MASS_SPRING_GUID = "{6c0b7f1e-2d4a-4e59-9a51-6a3f0c2b9d11}"

# (name, type, value reference, causality, variability, unit, start)
MASS_SPRING_VARIABLES: tuple[tuple[str, str, int, str, str, str, object], ...] = (
    ("m", "Real", 0, "parameter", "fixed", "kg", 1.0),
    ("k_wall", "Real", 1, "parameter", "fixed", "N/m", 1.0),
    ("c_wall", "Real", 2, "parameter", "fixed", "N.s/m", 0.0),
    ("k_couple", "Real", 3, "parameter", "fixed", "N/m", 0.0),
    ("x0", "Real", 4, "parameter", "fixed", "m", 0.0),
    ("v0", "Real", 5, "parameter", "fixed", "m/s", 0.0),
    ("fail_time", "Real", 6, "parameter", "fixed", "s", -1.0),
    ("fail_until", "Real", 7, "parameter", "fixed", "s", -1.0),
    ("max_step", "Real", 8, "parameter", "fixed", "s", 0.0),
    ("bad_time", "Real", 9, "parameter", "fixed", "s", -1.0),
    ("bad_value", "Real", 30, "parameter", "fixed", "m", 0.0),
    ("u", "Real", 10, "input", "continuous", "m", 0.0),
    ("f_in", "Real", 11, "input", "continuous", "N", 0.0),
    ("x", "Real", 20, "output", "continuous", "m", None),
    ("v", "Real", 21, "output", "continuous", "m/s", None),
    ("f_out", "Real", 22, "output", "continuous", "N", None),
    ("method", "Integer", 0, "parameter", "fixed", "", 0),
    ("n_substeps", "Integer", 1, "parameter", "fixed", "", 10),
    ("fail_status", "Integer", 2, "parameter", "fixed", "", 3),
    ("counter", "Integer", 3, "output", "discrete", "", None),
    ("tag_in", "Integer", 4, "input", "discrete", "", 0),
    ("tag_out", "Integer", 5, "output", "discrete", "", None),
    ("flag_in", "Boolean", 0, "input", "discrete", "", False),
    ("flag_out", "Boolean", 1, "output", "discrete", "", None),
    ("x_positive", "Boolean", 2, "output", "discrete", "", None),
)


def fmi2_headers() -> Path:
    """Folder of the FMI 2.0 C headers shipped with FMPy."""
    return Path(os.path.dirname(fmpy.__file__)) / "c-code"


def _start_text(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def mass_spring_model_description(
    can_get_and_set_state: bool = True, directional_derivatives: bool = True
) -> str:
    """Return the modelDescription.xml text of the mass–spring test FMU."""
    units = sorted({v[5] for v in MASS_SPRING_VARIABLES if v[5]})
    unit_defs = "".join(f"    <Unit name={quoteattr(u)}/>\n" for u in units)
    lines = []
    outputs = []
    for index, (name, kind, vr, causality, variability, unit, start) in enumerate(
        MASS_SPRING_VARIABLES, start=1
    ):
        attrs = f' unit="{unit}"' if unit else ""
        if start is not None:
            attrs += f' start="{_start_text(start)}"'
        initial = ' initial="exact"' if causality == "parameter" else ""
        if causality == "output":
            outputs.append(index)
        lines.append(
            f'    <ScalarVariable name="{name}" valueReference="{vr}" '
            f'causality="{causality}" variability="{variability}"{initial}>'
            f"<{kind}{attrs}/></ScalarVariable>"
        )
    outs = "".join(f'      <Unknown index="{i}"/>\n' for i in outputs)
    flag = "true" if can_get_and_set_state else "false"
    dd = "true" if directional_derivatives else "false"
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName="{MASS_SPRING_ID}" '
        f'guid="{MASS_SPRING_GUID}" variableNamingConvention="structured" '
        'numberOfEventIndicators="0">\n'
        f'  <CoSimulation modelIdentifier="{MASS_SPRING_ID}" '
        'canHandleVariableCommunicationStepSize="true" '
        f'canInterpolateInputs="true" canGetAndSetFMUstate="{flag}" '
        f'providesDirectionalDerivative="{dd}"/>\n'
        f"  <UnitDefinitions>\n{unit_defs}  </UnitDefinitions>\n"
        "  <ModelVariables>\n" + "\n".join(lines) + "\n  </ModelVariables>\n"
        f"  <ModelStructure>\n    <Outputs>\n{outs}    </Outputs>\n"
        f"    <InitialUnknowns>\n{outs}    </InitialUnknowns>\n  </ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


def _compile(source: Path, library: Path) -> None:
    cmd = [
        "gcc", "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wno-unused-parameter",
        f"-I{fmi2_headers()}", str(source), "-o", str(library),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {source.name} failed:\n{done.stderr}")


def build_mass_spring_fmu(
    out_dir: Path | None = None,
    can_get_and_set_state: bool = True,
    directional_derivatives: bool = True,
) -> Path:
    """Build (or reuse) the mass–spring test FMU and return the path of the ``.fmu`` file.

    Parameters
    ----------
    out_dir
        Target folder; ``fmus/build/test_fmus`` by default.
    can_get_and_set_state, directional_derivatives
        Capability flags written into the model description (the binary supports both).
    """
    xml = mass_spring_model_description(can_get_and_set_state, directional_derivatives)
    return _build_c_fmu("mass_spring", MASS_SPRING_ID, xml, "linux64", out_dir)


def _build_c_fmu(stem: str, model_id: str, xml: str, platform: str,
                 out_dir: Path | None) -> Path:
    """Compile ``fmus/test_fmus/<stem>.c`` into ``<stem>_<digest>.fmu`` with ``xml`` as its
    model description and the binary in ``binaries/<platform>/``; reused while the source
    and the description are unchanged."""
    source = FMU_SOURCES / "test_fmus" / f"{stem}.c"
    digest = hashlib.sha1(source.read_bytes() + xml.encode()).hexdigest()[:10]
    out_dir = Path(out_dir) if out_dir is not None else DEFAULT_FMU_DIR / "test_fmus"
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{stem}_{digest}.fmu"
    if target.exists():
        return target
    with tempfile.TemporaryDirectory(prefix="cosim-cfmu-", dir=out_dir) as tmp:
        library = Path(tmp) / f"{model_id}.so"
        _compile(source, library)
        partial = Path(tmp) / target.name
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", xml)
            archive.write(library, f"binaries/{platform}/{model_id}.so")
        os.replace(partial, target)  # atomic: concurrent builds cannot see a partial file
    return target


# ------------------------------------------------------------------------------ FMI 3.0
MASS_SPRING3_ID = "cosim_mass_spring3"
MASS_SPRING3_TOKEN = "{0f4e2a8c-5b7d-4c1e-8f36-2d9b7a1c4e53}"

_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
_FMI3_VR_OFFSET = {"Real": 0, "Integer": 40, "Boolean": 50}
_FMI3_DROPPED = {"bad_time", "bad_value"}

MASS_SPRING3_VARIABLES: tuple[tuple[str, str, int, str, str, str, object], ...] = (
    ("time", "Float64", 60, "independent", "continuous", "s", None),
    *((name, _FMI3_TYPES[kind], vr + _FMI3_VR_OFFSET[kind], causality, variability, unit, start)
      for name, kind, vr, causality, variability, unit, start in MASS_SPRING_VARIABLES
      if name not in _FMI3_DROPPED),
    ("terminate_time", "Float64", 9, "parameter", "fixed", "s", -1.0),
    ("counter64", "Int64", 46, "output", "discrete", "", None),
)
"""Variables of the FMI 3.0 mass–spring FMU: those of the FMI 2.0 one with the same names
and start values (without the bad values), as Float64, Int32 and Boolean with value
references unique across types, plus ``time``, ``terminate_time`` and the Int64 output
``counter64``."""


def mass_spring3_model_description(
    can_get_and_set_state: bool = True, directional_derivatives: bool = True
) -> str:
    """Return the FMI 3.0 modelDescription.xml text of the mass–spring test FMU."""
    units = sorted({v[5] for v in MASS_SPRING3_VARIABLES if v[5]})
    unit_defs = "".join(f"    <Unit name={quoteattr(u)}/>\n" for u in units)
    lines, outputs = [], []
    for name, kind, vr, causality, variability, unit, start in MASS_SPRING3_VARIABLES:
        attrs = f' unit="{unit}"' if unit and kind == "Float64" else ""
        if start is not None:
            attrs += f' start="{_start_text(start)}"'
        if causality == "parameter":
            attrs += ' initial="exact"'
        if causality == "output":
            outputs.append(vr)
        lines.append(f'    <{kind} name="{name}" valueReference="{vr}" causality="{causality}" '
                     f'variability="{variability}"{attrs}/>')
    structure = "".join(f'    <Output valueReference="{vr}"/>\n' for vr in outputs)
    structure += "".join(f'    <InitialUnknown valueReference="{vr}"/>\n' for vr in outputs)
    flag = "true" if can_get_and_set_state else "false"
    dd = "true" if directional_derivatives else "false"
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="3.0" modelName="{MASS_SPRING3_ID}" '
        f'instantiationToken="{MASS_SPRING3_TOKEN}" variableNamingConvention="structured">\n'
        f'  <CoSimulation modelIdentifier="{MASS_SPRING3_ID}" '
        'canHandleVariableCommunicationStepSize="true" '
        f'canGetAndSetFMUState="{flag}" providesDirectionalDerivatives="{dd}"/>\n'
        f"  <UnitDefinitions>\n{unit_defs}  </UnitDefinitions>\n"
        "  <ModelVariables>\n" + "\n".join(lines) + "\n  </ModelVariables>\n"
        f"  <ModelStructure>\n{structure}  </ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


def build_mass_spring3_fmu(
    out_dir: Path | None = None,
    can_get_and_set_state: bool = True,
    directional_derivatives: bool = True,
) -> Path:
    """Build (or reuse) the FMI 3.0 mass–spring test FMU and return the ``.fmu`` path.

    The binary goes to the FMI 3.0 platform folder ``binaries/x86_64-linux``. Parameters as in
    :func:`build_mass_spring_fmu`.
    """
    xml = mass_spring3_model_description(can_get_and_set_state, directional_derivatives)
    return _build_c_fmu("mass_spring3", MASS_SPRING3_ID, xml, "x86_64-linux", out_dir)
