"""Stable case identifiers: a readable slug of the varied values and a short hash.

The hash covers the base scenario and every override that changes it, in canonical form (keys
sorted, numbers as floats, so ``120`` and ``120.0`` are the same case, and an override equal
to the base value is no override), and the version of cosim, so the same
case of the same sweep has the same id in every run, on every machine, and a changed base
scenario or a new version of the models gives new ids: results of an earlier base or of
earlier models are never mistaken for the current ones.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping
from typing import Any

import cosim
from cosim.scenario.config import Scenario, to_dict

HASH_LENGTH = 10
"""Hex digits of the hash kept in the id (40 bits: collisions are negligible in a sweep)."""

SLUG_LENGTH = 60
"""Longest readable part of an id, in characters."""

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def canonical(value: Any) -> Any:
    """A JSON-ready canonical form: numbers as floats, tuples as lists, mappings sorted."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, Mapping):
        return {str(k): canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    return repr(value)


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return format(value, "g")
    if isinstance(value, (list, tuple)):
        return "_".join(_text(v) for v in value)
    return str(value)


def slug(parameters: Mapping[str, Any]) -> str:
    """The readable part: ``start_s-0.54_speed_kmh-160`` (file-name safe, bounded length)."""
    parts = [f"{key.rpartition('.')[2]}-{_text(value)}" for key, value in parameters.items()]
    text = _UNSAFE.sub("_", "_".join(parts)).strip("_") or "case"
    return text[:SLUG_LENGTH]


def _same_as_base(tables: Mapping[str, Mapping[str, Any]], dotted: str, value: Any) -> bool:
    """Whether the base scenario (``tables``, :func:`to_dict`) has ``table.key`` at
    ``value`` already (in canonical form)."""
    section, _, key = dotted.partition(".")
    table = tables.get(section, {})
    return key in table and canonical(table[key]) == canonical(value)


def case_id(base: Scenario, overrides: Mapping[str, Any], parameters: Mapping[str, Any]) -> str:
    """The id of the case ``base.with_overrides(overrides)``.

    Parameters
    ----------
    base
        The sweep's base scenario.
    overrides
        Every override of the case (fixed and varied).
    parameters
        The varied ones, for the readable slug.

    Returns
    -------
    str
        ``"<slug>-<hash>"``, e.g. ``"start_s-0.54-3f9a0c21be"``.
    """
    tables = to_dict(base)
    effective = {key: value for key, value in overrides.items()
                 if not _same_as_base(tables, key, value)}
    payload = json.dumps(
        {"base": canonical(tables), "overrides": canonical(effective),
         "version": cosim.__version__},
        sort_keys=True,
        separators=(",", ":"),
    )
    digest = hashlib.sha256(payload.encode("utf-8")).hexdigest()[:HASH_LENGTH]
    return f"{slug(parameters)}-{digest}"
