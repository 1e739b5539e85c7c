"""Write a scenario (tables of scalars and arrays) as TOML that :mod:`tomllib` reads back.

Each case of a sweep is written as a complete scenario file beside its result, so any case
can be re-run alone with ``cosim run``. Only what scenarios contain is supported: one level
of tables holding strings, booleans, integers, floats and flat arrays of those.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any


def toml_value(value: Any) -> str:
    """One TOML value.

    Raises
    ------
    TypeError
        A value a scenario cannot hold (nested tables, ``None``, other objects).
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as a TOML value")


def dumps_tables(tables: Mapping[str, Mapping[str, Any]], header: str = "") -> str:
    """TOML text of ``{table: {key: value}}``, with an optional comment header."""
    lines = [f"# {line}" for line in header.splitlines()]
    for name, table in tables.items():
        if lines:
            lines.append("")
        lines.append(f"[{name}]")
        lines.extend(f"{key} = {toml_value(value)}" for key, value in table.items())
    return "\n".join(lines) + "\n"
