"""Read a system description from TOML.

::

    name = "oscillator"

    [[component]]
    name = "left"
    fmu = "mass_spring.fmu"          # relative to this file
    [component.start]
    m = 1.0
    x0 = 1.0

    [[connection]]
    from = "left.x"
    to = "right.u"
    scale = 1.0                      # optional, Real only
    offset = 0.0                     # optional, Real only
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from cosim.errors import ConfigurationError
from cosim.master.system import ComponentSpec, ConnectionSpec, SystemDescription, split_reference

_COMPONENT_KEYS = {"name", "fmu", "start"}
_CONNECTION_KEYS = {"from", "to", "scale", "offset"}


def load_toml_system(path: str | Path) -> SystemDescription:
    """Read a TOML system description; every problem is reported in one ConfigurationError."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigurationError([str(exc)], str(path)) from exc
    problems: list[str] = []
    unknown = set(data) - {"name", "component", "connection"}
    problems += [f"unknown top-level key {k!r}" for k in sorted(unknown)]
    components = []
    for k, entry in enumerate(data.get("component", [])):
        where = f"component[{k}]"
        problems += [f"{where}: unknown key {x!r}" for x in sorted(set(entry) - _COMPONENT_KEYS)]
        if "name" not in entry or "fmu" not in entry:
            problems.append(f"{where}: 'name' and 'fmu' are required")
            continue
        source = Path(entry["fmu"])
        if not source.is_absolute():
            source = path.parent / source
        components.append(ComponentSpec(entry["name"], source, dict(entry.get("start", {}))))
    connections = []
    for k, entry in enumerate(data.get("connection", [])):
        where = f"connection[{k}]"
        problems += [f"{where}: unknown key {x!r}" for x in sorted(set(entry) - _CONNECTION_KEYS)]
        try:
            src = split_reference(entry["from"])
            dst = split_reference(entry["to"])
        except (KeyError, ValueError, AttributeError) as exc:
            problems.append(f"{where}: 'from' and 'to' must be 'instance.variable' ({exc})")
            continue
        connections.append(ConnectionSpec(*src, *dst, float(entry.get("scale", 1.0)),
                                          float(entry.get("offset", 0.0))))
    if problems:
        raise ConfigurationError(problems, str(path))
    return SystemDescription(data.get("name", path.stem), tuple(components), tuple(connections))
