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
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigurationError([str(exc)], str(path)) from exc
    problems: list[str] = []
    unknown = set(data) - {"name", "component", "connection"}
    problems += [f"unknown top-level key {k!r}" for k in sorted(unknown)]
    if not isinstance(data.get("name", ""), str):
        problems.append("name: expected a string")
    components = []
    for k, entry in enumerate(_tables(data, "component", problems)):
        where = f"component[{k}]"
        problems += [f"{where}: unknown key {x!r}" for x in sorted(set(entry) - _COMPONENT_KEYS)]
        if "name" not in entry or "fmu" not in entry:
            problems.append(f"{where}: 'name' and 'fmu' are required")
            continue
        start = entry.get("start", {})
        wrong = [f"'{key}' must be a {kind}" for key, value, kind in (
            ("name", entry["name"], "string"), ("fmu", entry["fmu"], "string"),
            ("start", start, "table")) if not isinstance(value, dict if kind == "table" else str)]
        if wrong:
            problems.append(f"{where}: " + ", ".join(wrong))
            continue
        source = Path(entry["fmu"])
        if not source.is_absolute():
            source = path.parent / source
        components.append(ComponentSpec(entry["name"], source, dict(start)))
    connections = []
    for k, entry in enumerate(_tables(data, "connection", problems)):
        where = f"connection[{k}]"
        problems += [f"{where}: unknown key {x!r}" for x in sorted(set(entry) - _CONNECTION_KEYS)]
        try:
            src = split_reference(entry["from"])
            dst = split_reference(entry["to"])
        except (KeyError, ValueError, AttributeError, TypeError) as exc:
            problems.append(f"{where}: 'from' and 'to' must be 'instance.variable' ({exc})")
            continue
        numbers = {key: entry.get(key, default) for key, default in (("scale", 1.0),
                                                                      ("offset", 0.0))}
        bad = [key for key, value in numbers.items()
               if isinstance(value, bool) or not isinstance(value, int | float)]
        if bad:
            problems.append(f"{where}: {' and '.join(bad)} must be "
                            + ("a number" if len(bad) == 1 else "numbers"))
            continue
        connections.append(ConnectionSpec(*src, *dst, float(numbers["scale"]),
                                          float(numbers["offset"])))
    if problems:
        raise ConfigurationError(problems, str(path))
    return SystemDescription(data.get("name", path.stem), tuple(components), tuple(connections))


def _tables(data: dict, key: str, problems: list[str]) -> list[dict]:
    """The ``[[key]]`` tables of ``data`` (a problem, and none, when it is not a list of
    tables)."""
    entries = data.get(key, [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        problems.append(f"{key}: expected [[{key}]] tables")
        return []
    return entries
