"""Writing and completing FMI 2.0 ``modelDescription.xml`` files.

pythonfmu writes ModelStructure/Outputs only and no units; :func:`complete_model_description`
adds the unit definitions, the ``unit`` attributes, the output dependencies and the
InitialUnknowns, and sets the co-simulation capability flags, so that
``fmpy.validation.validate_fmu`` reports no problems. :func:`model_description_xml` writes a
complete description from a variable table (the C vehicle FMU).
"""

from __future__ import annotations

import datetime
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from cosim.interface.variables import UNIT_BASE, UNIT_FACTOR

__all__ = [
    "FmuVariable",
    "complete_model_description",
    "model_description_xml",
    "rewrite_fmu_model_description",
]

Dependencies = Callable[[str], Sequence[str] | None]
"""Output name -> names of the inputs it depends on (``None``: on every input)."""

_BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class FmuVariable:
    """One ScalarVariable of a model description written from a table.

    Attributes
    ----------
    name, type, causality, variability
        FMI attributes (type ``Real``/``Integer``/``Boolean``).
    value_reference
        Value reference (unique per type).
    start
        Start value, or ``None`` (outputs, ``initial="calculated"``).
    unit
        Unit name of a Real, or ``None``.
    description
        Text for the ``description`` attribute.
    """

    name: str
    type: str
    causality: str
    variability: str
    value_reference: int
    start: float | int | bool | None = None
    unit: str | None = None
    description: str = ""


def _unit_definitions(units: set[str]) -> ET.Element:
    node = ET.Element("UnitDefinitions")
    for unit in sorted(units):
        u = ET.SubElement(node, "Unit", name=unit)
        base = {k: str(v) for k, v in sorted(UNIT_BASE[unit].items(), key=lambda kv:
                                             _BASE_ORDER.index(kv[0]))}
        if unit in UNIT_FACTOR:
            base["factor"] = repr(UNIT_FACTOR[unit])
        ET.SubElement(u, "BaseUnit", base)
    return node


def _format_start(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return f"{float(value):.17g}"


def _model_structure(
    variables: Sequence[ET.Element], dependencies: Dependencies
) -> ET.Element:
    index = {v.get("name"): n for n, v in enumerate(variables, start=1)}
    structure = ET.Element("ModelStructure")
    outputs = [v for v in variables if v.get("causality") == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for v in outputs:
            attrib = {"index": str(index[v.get("name")])}
            deps = dependencies(v.get("name"))
            if deps is not None:
                attrib["dependencies"] = " ".join(str(index[d]) for d in deps)
                attrib["dependenciesKind"] = " ".join("dependent" for _ in deps)
            ET.SubElement(node, "Unknown", attrib)
    initial = [v for v in outputs if v.get("initial", "calculated") in ("approx", "calculated")]
    initial += [v for v in variables if v.get("causality") == "calculatedParameter"]
    if initial:
        node = ET.SubElement(structure, "InitialUnknowns")
        for v in sorted(initial, key=lambda v: index[v.get("name")]):
            ET.SubElement(node, "Unknown", index=str(index[v.get("name")]))
    return structure


def _insert_unit_definitions(root: ET.Element, units: set[str]) -> None:
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if not units:
        return
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, _unit_definitions(units))


def complete_model_description(
    xml: bytes,
    units: Mapping[str, str],
    dependencies: Dependencies,
    capabilities: Mapping[str, bool] | None = None,
) -> bytes:
    """Complete a pythonfmu model description.

    Parameters
    ----------
    xml
        The ``modelDescription.xml`` written by pythonfmu.
    units
        Variable name -> unit name for Real variables (names not listed stay unitless).
    dependencies
        See :data:`Dependencies`.
    capabilities
        CoSimulation attributes to set (``canGetAndSetFMUstate``...).

    Returns
    -------
    bytes
        The completed description (UTF-8).
    """
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables").findall("ScalarVariable")
    used: set[str] = set()
    for v in variables:
        unit = units.get(v.get("name"))
        real = v.find("Real")
        if unit and real is not None:
            real.set("unit", unit)
            used.add(unit)
    _insert_unit_definitions(root, used)
    cs = root.find("CoSimulation")
    for key, value in (capabilities or {}).items():
        cs.set(key, "true" if value else "false")
    root.remove(root.find("ModelStructure"))
    root.append(_model_structure(variables, dependencies))
    return _pretty(root)


def model_description_xml(
    model_name: str,
    model_identifier: str,
    guid: str,
    variables: Sequence[FmuVariable],
    dependencies: Dependencies,
    description: str = "",
    capabilities: Mapping[str, bool] | None = None,
) -> bytes:
    """Write a complete co-simulation model description from a variable table.

    Returns
    -------
    bytes
        ``modelDescription.xml`` (UTF-8).
    """
    now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=model_name,
        guid=guid,
        description=description,
        generationTool="cosim build-fmus",
        generationDateAndTime=now,
        variableNamingConvention="structured",
    )
    cs_attrib = {"modelIdentifier": model_identifier, "canHandleVariableCommunicationStepSize":
                 "true", "canNotUseMemoryManagementFunctions": "true"}
    for key, value in (capabilities or {}).items():
        cs_attrib[key] = "true" if value else "false"
    ET.SubElement(root, "CoSimulation", cs_attrib)
    _insert_unit_definitions(root, {v.unit for v in variables if v.unit})
    model_variables = ET.SubElement(root, "ModelVariables")
    for var in variables:
        attrib = {"name": var.name, "valueReference": str(var.value_reference),
                  "causality": var.causality, "variability": var.variability}
        if var.description:
            attrib["description"] = var.description
        if var.causality == "parameter" or var.variability == "constant":
            attrib["initial"] = "exact"
        node = ET.SubElement(model_variables, "ScalarVariable", attrib)
        type_attrib = {}
        if var.start is not None:
            type_attrib["start"] = _format_start(var.start)
        if var.unit:
            type_attrib["unit"] = var.unit
        ET.SubElement(node, var.type, type_attrib)
    root.append(_model_structure(model_variables.findall("ScalarVariable"), dependencies))
    return _pretty(root)


def _pretty(root: ET.Element) -> bytes:
    text = ET.tostring(root, encoding="UTF-8")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def rewrite_fmu_model_description(fmu: Path, edit: Callable[[bytes], bytes]) -> None:
    """Replace ``modelDescription.xml`` inside an FMU archive by ``edit(old)``."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as zin:
        entries = [(info, zin.read(info.filename)) for info in zin.infolist()]
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for info, data in entries:
            if info.filename == "modelDescription.xml":
                data = edit(data)
            zout.writestr(info.filename, data)
    tmp.replace(fmu)
