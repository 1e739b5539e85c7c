"""Read a system description from SSP 1.0: a ``.ssd`` file or an ``.ssp`` archive.

Supported subset: one ``ssd:System`` whose ``ssd:Elements`` are ``ssd:Component`` elements of
type ``application/x-fmu-sharedlibrary`` (``source`` relative to the ``.ssd`` file, as
``resources/x.fmu`` inside an ``.ssp``); inline ``ssd:ParameterBindings`` of components holding
``ssv:ParameterSet`` values (Real, Integer, Boolean, String) in the FMU's own units;
``ssd:Connection`` elements with an optional ``ssc:LinearTransformation factor offset``
(``ssd:ConnectionGeometry`` and annotations are layout and ignored). SSP converts connected
values between their units by itself and applies a transformation on top; this reader does
not convert units, so a connection whose ends have different units must set
``suppressUnitConversion="true"`` and give the whole conversion as its transformation (the
master then checks it against the FMUs' unit definitions). Anything else that would change
the results (nested systems, external parameter files, parameter mappings, bindings on the
system, a binding ``prefix``, a unit on a parameter value, other transformations) is refused.
"""

from __future__ import annotations

import contextlib
import shutil
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterator
from pathlib import Path

from cosim.errors import ConfigurationError
from cosim.master.extraction import extract_fmu, safe_temporary_folder
from cosim.master.system import ComponentSpec, ConnectionSpec, SystemDescription

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}


def _tag(prefix: str, name: str) -> str:
    return f"{{{NS[prefix]}}}{name}"


def _boolean(text: str) -> bool:
    value = text.strip().lower()
    if value not in ("true", "1", "false", "0"):
        raise ValueError(f"not a Boolean: {text!r}")
    return value in ("true", "1")


def _parameter_value(parameter: ET.Element, where: str, problems: list[str]
                     ) -> float | int | bool | str | None:
    """The value of an ``ssv:Parameter`` (None, with the reason in ``problems``, when it has
    none this reader can take)."""
    name = parameter.get("name")
    for kind, convert in (("Real", float), ("Integer", int), ("Boolean", _boolean),
                          ("String", str)):
        node = parameter.find(f"ssv:{kind}", NS)
        if node is None:
            continue
        text = node.get("value")
        if text is None:
            problems.append(f"{where}: parameter {name!r}: ssv:{kind} without a value")
            return None
        if node.get("unit"):
            problems.append(f"{where}: parameter {name!r}: a value with a unit "
                            f"({node.get('unit')!r}) is not converted by this reader; give it "
                            "in the FMU variable's unit, without the attribute")
            return None
        try:
            return convert(text)
        except ValueError:
            problems.append(f"{where}: parameter {name!r}: {text!r} is not an ssv:{kind} value")
            return None
    problems.append(f"{where}: parameter {name!r} has no Real, Integer, Boolean or String "
                    "value")
    return None


def _component(node: ET.Element, base: Path, problems: list[str]) -> ComponentSpec | None:
    name = node.get("name")
    source = node.get("source")
    kind = node.get("type", "application/x-fmu-sharedlibrary")
    if not name or not source:
        problems.append("ssd:Component needs 'name' and 'source'")
        return None
    if kind != "application/x-fmu-sharedlibrary":
        problems.append(f"component {name}: type {kind!r} is not supported")
    start: dict[str, float | int | bool | str] = {}
    for binding in node.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if binding.get("source"):
            problems.append(f"component {name}: external parameter files are not supported")
        if binding.get("prefix"):
            problems.append(f"component {name}: a parameter binding's prefix is not supported")
        if binding.find("ssd:ParameterMapping", NS) is not None:
            problems.append(f"component {name}: parameter mappings are not supported")
        for parameter in binding.findall(
                "ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
            if not parameter.get("name"):
                problems.append(f"component {name}: a parameter without a name")
                continue
            value = _parameter_value(parameter, f"component {name}", problems)
            if value is not None:
                start[parameter.get("name")] = value
    path = Path(source)
    return ComponentSpec(name, path if path.is_absolute() else base / path, start)


def _connection(node: ET.Element, problems: list[str]) -> ConnectionSpec | None:
    keys = ("startElement", "startConnector", "endElement", "endConnector")
    values = [node.get(k) for k in keys]
    if not all(values):
        problems.append(f"ssd:Connection needs {', '.join(keys)} (got {values})")
        return None
    scale, offset = 1.0, 0.0
    transformation = node.find("ssc:LinearTransformation", NS)
    if transformation is not None:
        try:
            scale = float(transformation.get("factor", 1.0))
            offset = float(transformation.get("offset", 0.0))
        except ValueError:
            problems.append(f"connection {values}: ssc:LinearTransformation factor and offset "
                            "must be numbers")
            return None
    layout = {_tag("ssd", "ConnectionGeometry"), _tag("ssd", "Annotations"),
              _tag("ssc", "LinearTransformation")}
    others = [child.tag for child in node if child.tag not in layout]
    if others:
        problems.append(f"connection {values}: only ssc:LinearTransformation is supported "
                        f"(found {', '.join(others)})")
    suppress = node.get("suppressUnitConversion", "false").strip().lower() in ("true", "1")
    return ConnectionSpec(*values, scale, offset, automatic_units=not suppress)


def load_ssd(path: str | Path) -> SystemDescription:
    """Read an ``.ssd`` file; component sources are resolved relative to its folder."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ConfigurationError([str(exc)], str(path)) from exc
    problems: list[str] = []
    if root.tag != _tag("ssd", "SystemStructureDescription"):
        raise ConfigurationError(["root element is not ssd:SystemStructureDescription"],
                                 str(path))
    system = root.find("ssd:System", NS)
    if system is None:
        raise ConfigurationError(["no ssd:System element"], str(path))
    if system.find("ssd:ParameterBindings", NS) is not None:
        problems.append("parameter bindings of the ssd:System are not supported (bind the "
                        "parameters on each ssd:Component)")
    components = []
    for node in system.findall("ssd:Elements/*", NS):
        if node.tag != _tag("ssd", "Component"):
            problems.append(f"element {node.tag} is not supported (only ssd:Component)")
            continue
        spec = _component(node, path.parent, problems)
        if spec is not None:
            components.append(spec)
    connections = [c for c in (_connection(n, problems)
                               for n in system.findall("ssd:Connections/ssd:Connection", NS))
                   if c is not None]
    if problems:
        raise ConfigurationError(problems, str(path))
    name = system.get("name") or root.get("name") or path.stem
    return SystemDescription(name, tuple(components), tuple(connections))


class SspPackage:
    """An ``.ssp`` archive extracted to a safe temporary folder; use as a context manager.

    ``description`` is the system read from ``SystemStructure.ssd`` with component sources in the
    extracted folder; the folder is removed by :meth:`close`.
    """

    def __init__(self, path: str | Path) -> None:
        path = self.path = Path(path)
        if not zipfile.is_zipfile(path):
            raise ConfigurationError(["not an SSP archive (not a zip file)"], str(path))
        with zipfile.ZipFile(path) as archive:
            if "SystemStructure.ssd" not in archive.namelist():
                raise ConfigurationError(["SystemStructure.ssd is missing"], str(path))
        self.folder = safe_temporary_folder(prefix="cosim-ssp-")
        try:
            extract_fmu(path, self.folder)
            self.description = load_ssd(self.folder / "SystemStructure.ssd")
        except ConfigurationError as exc:
            self.close()
            raise self.named_in_archive(exc) from None
        except BaseException:
            self.close()
            raise

    def named_in_archive(self, exc: ConfigurationError) -> ConfigurationError:
        """``exc`` with the extracted files named in the archive (``system.ssp!/resources/
        x.fmu``) instead of in the temporary folder, which is gone when it is read."""
        folder, inside = f"{self.folder}/", f"{self.path}!/"
        return ConfigurationError([p.replace(folder, inside) for p in exc.problems],
                                  exc.context.replace(folder, inside))

    @contextlib.contextmanager
    def naming(self) -> Iterator[None]:
        """Within the block, a :class:`ConfigurationError` (a refused FMU of the archive, a
        validation problem) names the archive's files (:meth:`named_in_archive`)."""
        try:
            yield
        except ConfigurationError as exc:
            raise self.named_in_archive(exc) from None

    def close(self) -> None:
        """Remove the extracted folder."""
        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self) -> SspPackage:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_ssd(description: SystemDescription, path: str | Path) -> None:
    """Write ``description`` as an ``.ssd`` file (sources relative to its folder when possible)."""
    path = Path(path)
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(_tag("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": description.name})
    system = ET.SubElement(root, _tag("ssd", "System"), {"name": description.name})
    elements = ET.SubElement(system, _tag("ssd", "Elements"))
    for comp in description.components:
        try:
            source = comp.source.resolve().relative_to(path.parent.resolve()).as_posix()
        except ValueError:
            source = str(comp.source.resolve())
        node = ET.SubElement(elements, _tag("ssd", "Component"),
                             {"name": comp.name, "source": source,
                              "type": "application/x-fmu-sharedlibrary"})
        if comp.start_values:
            bindings = ET.SubElement(node, _tag("ssd", "ParameterBindings"))
            values = ET.SubElement(ET.SubElement(bindings, _tag("ssd", "ParameterBinding")),
                                   _tag("ssd", "ParameterValues"))
            pset = ET.SubElement(values, _tag("ssv", "ParameterSet"),
                                 {"version": "1.0", "name": comp.name})
            params = ET.SubElement(pset, _tag("ssv", "Parameters"))
            for name, value in comp.start_values.items():
                p = ET.SubElement(params, _tag("ssv", "Parameter"), {"name": name})
                kind = ("Boolean" if isinstance(value, bool) else
                        "Integer" if isinstance(value, int) else
                        "String" if isinstance(value, str) else "Real")
                text = (str(value).lower() if isinstance(value, bool) else
                        value if isinstance(value, str) else repr(value))
                ET.SubElement(p, _tag("ssv", kind), {"value": text})
    connections = ET.SubElement(system, _tag("ssd", "Connections"))
    for conn in description.connections:
        attributes = {
            "startElement": conn.source_component, "startConnector": conn.source_variable,
            "endElement": conn.target_component, "endConnector": conn.target_variable}
        if not conn.automatic_units:  # the transformation is the whole conversion
            attributes["suppressUnitConversion"] = "true"
        node = ET.SubElement(connections, _tag("ssd", "Connection"), attributes)
        if conn.scale != 1.0 or conn.offset != 0.0:
            ET.SubElement(node, _tag("ssc", "LinearTransformation"),
                          {"factor": repr(conn.scale), "offset": repr(conn.offset)})
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
