"""Load frozen dataclasses from TOML tables, collecting every problem before failing.

A configuration section is a frozen dataclass whose fields carry type hints (``float``,
``int``, ``bool``, ``str``, ``tuple[float, ...]``, ``X | None``, nested dataclasses) and an
optional ``metadata={"check": callable}`` returning a problem message or ``None``. The loader
reports unknown keys, wrong types, missing required keys and failed checks, each with its
dotted key, in one :class:`cosim.errors.ConfigurationError`.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from cosim.errors import ConfigurationError

T = TypeVar("T")

Check = Callable[[Any], "str | None"]


def finite(value: float) -> str | None:
    """Check: a finite number (not ±inf; NaN is refused for every number)."""
    return None if math.isfinite(value) else f"must be finite, got {value!r}"


def positive(value: float) -> str | None:
    """Check: strictly positive and finite."""
    if not value > 0:
        return f"must be positive, got {value!r}"
    return None if value < math.inf else f"must be finite, got {value!r}"


def non_negative(value: float) -> str | None:
    """Check: zero or positive, finite."""
    if not value >= 0:
        return f"must not be negative, got {value!r}"
    return None if value < math.inf else f"must be finite, got {value!r}"


def one_of(*choices: str) -> Check:
    """Check: one of the given strings."""

    def check(value: str) -> str | None:
        return None if value in choices else f"must be one of {', '.join(choices)}; got {value!r}"

    return check


def in_range(lo: float, hi: float, open_low: bool = False, open_high: bool = False) -> Check:
    """Check: lo <= value <= hi (< at an open end)."""
    left, right = "(" if open_low else "[", ")" if open_high else "]"

    def check(value: float) -> str | None:
        above = value > lo if open_low else value >= lo
        below = value < hi if open_high else value <= hi
        return None if above and below else f"must lie in {left}{lo}, {hi}{right}, got {value!r}"

    return check


def field(default: Any = dataclasses.MISSING, check: Check | None = None, doc: str = "") -> Any:
    """A dataclass field with an optional value check and a one-line description."""
    meta = {"check": check, "doc": doc}
    if isinstance(default, (list, dict, set)):
        raise TypeError("use tuples for sequence defaults")
    return dataclasses.field(default=default, metadata=meta)


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, key: str, problems: list[str],
             failed: set[str] | None = None) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return _convert(value, inner[0], key, problems, failed)
        for arg in inner:
            trial: list[str] = []
            out = _convert(value, arg, key, trial)
            if not trial:
                return out
        problems.append(f"{key}: expected {' or '.join(_type_name(a) for a in inner)}, "
                        f"got {type(value).__name__}")
        return None
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            problems.append(f"{key}: expected a list, got {type(value).__name__}")
            return None
        (item_type, *_rest) = typing.get_args(tp) or (Any,)
        return tuple(_convert(v, item_type, f"{key}[{i}]", problems) for i, v in enumerate(value))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            problems.append(f"{key}: expected a table, got {type(value).__name__}")
            return None
        nested: list[str] = []
        obj = _build(tp, value, key, nested, failed if failed is not None else set())
        problems.extend(nested)
        return obj
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            problems.append(f"{key}: expected a number, got {type(value).__name__} {value!r}")
            return None
        if math.isnan(value):  # TOML and --set read nan (and inf) as numbers
            problems.append(f"{key}: expected a number, got nan")
            return None
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            problems.append(f"{key}: expected an integer, got {type(value).__name__} {value!r}")
            return None
        return value
    if tp is bool:
        if not isinstance(value, bool):
            problems.append(f"{key}: expected true or false, got {type(value).__name__} "
                            f"{value!r}")
            return None
        return value
    if tp is str:
        if not isinstance(value, str):
            problems.append(f"{key}: expected a string, got {type(value).__name__}")
            return None
        return value
    if tp is Any:
        return value
    raise TypeError(f"unsupported configuration type {tp!r} for {key}")


def _build(cls: type[T], data: Mapping[str, Any], prefix: str, problems: list[str],
           failed: set[str]) -> T | None:
    """Build ``cls`` from ``data``; a field that fails is reported in ``problems``, its key
    added to ``failed`` and its default used in its place, so that the cross-field checks
    can still run. Returns ``None`` only when a required field is missing or failed."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    dot = f"{prefix}." if prefix else ""
    for key in data:
        if key not in fields:
            known = ", ".join(sorted(fields))
            problems.append(f"{dot}{key}: unknown key (known keys: {known})")
    values: dict[str, Any] = {}
    complete = True
    for name, f in fields.items():
        key = f"{dot}{name}"
        has_default = f.default is not dataclasses.MISSING
        if name in data and dataclasses.is_dataclass(hints[name]) and isinstance(
                data[name], Mapping):
            value = _build(hints[name], data[name], key, problems, failed)
            if value is None:  # a required key of the section is missing or failed
                failed.add(key)
                if not has_default:
                    complete = False
                    continue
                value = f.default
            values[name] = value
        elif name in data:
            local: list[str] = []
            value = _convert(data[name], hints[name], key, local, failed)
            check = f.metadata.get("check")
            if not local and check is not None and value is not None:
                msg = check(value)
                if msg:
                    local.append(f"{key}: {msg}")
            problems.extend(local)
            if local:
                failed.add(key)
                if not has_default:
                    complete = False
                    continue
                value = f.default
            values[name] = value
        elif not has_default and f.default_factory is dataclasses.MISSING:
            problems.append(f"{key}: required key missing")
            complete = False
    return cls(**values) if complete else None


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The tables of the TOML file ``path`` (a ``what`` file: "scenario", "sweep").

    Raises
    ------
    ConfigurationError
        The file is missing, a folder or unreadable (context ``what``), or is not UTF-8
        TOML (context the file).
    """
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigurationError([f"{path}: no such file"], what) from None
    except IsADirectoryError:
        raise ConfigurationError([f"{path}: is a folder, not a {what} file"], what) from None
    except UnicodeDecodeError as exc:
        raise ConfigurationError([f"not UTF-8 text ({exc.reason} at byte {exc.start}): a "
                                  "TOML file is UTF-8"], str(path)) from None
    except OSError as exc:  # permissions, a device
        raise ConfigurationError([f"{path}: cannot be read ({exc.strerror or exc})"],
                                 what) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError([f"not valid TOML: {exc}"], str(path)) from None


def load_dataclass(cls: type[T], data: Mapping[str, Any], context: str = "") -> T:
    """Build ``cls`` from a parsed TOML mapping, or raise one ConfigurationError.

    Cross-field checks go in the dataclass's optional ``problems()`` method, which returns a
    list of messages naming every key they involve (``"bridge.spans_m: … bridge.length_m
    …"``). They run together with the field checks, with defaults standing in for fields that
    failed; a cross-field message naming a failed key is dropped (its field's own message
    says what is wrong).
    """
    problems: list[str] = []
    failed: set[str] = set()
    obj = _build(cls, data, "", problems, failed)
    if obj is not None and hasattr(obj, "problems"):
        problems.extend(msg for msg in obj.problems()
                        if not any(key in msg for key in failed))
    if problems:
        raise ConfigurationError(problems, context)
    assert obj is not None
    return obj
