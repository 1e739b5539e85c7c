"""Sweep files: a base scenario and the parameters to vary, expanded into cases.

A sweep file is TOML::

    [sweep]
    name = "timing"                 # short name, used in the summary
    base = "paper.toml"             # base scenario, relative to the sweep file
    mode = "product"                # "product" (every combination) or "zip" (element-wise)
    runner = "cosim.study.run:run_scenario_file"   # optional: the case runner
    metrics = "cosim.results:summary_metrics"      # optional: metrics of a result file

    [fixed]                         # optional: overrides applied to every case
    "solver.step_s" = 0.005

    [parameters]                    # dotted scenario keys and their values
    "earthquake.start_s" = [0.54, 3.11, 5.67]
    "train.speed_kmh" = { start = 80, stop = 200, step = 20 }
    "earthquake.scale" = { start = 0.5, stop = 1.5, num = 5 }

A range ``{start, stop, step}`` runs on the integer grid ``start + k*step`` up to and
including ``stop`` when ``stop`` lies on the grid; ``{start, stop, num}`` is
:func:`numpy.linspace`. Ranges of integers stay integers. In ``zip`` mode every parameter
must have the same number of values. :func:`load_sweep` reports every problem of the file in
one :class:`cosim.errors.ConfigurationError`; values a scenario rejects (a negative speed)
are not the sweep's problem: that case fails alone when it runs.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.batch.case_id import case_id
from cosim.config_schema import read_toml
from cosim.errors import ConfigurationError
from cosim.scenario.config import Scenario, load_scenario

DEFAULT_RUNNER = "cosim.study.run:run_scenario_file"
"""The case runner of real sweeps: one co-simulation from a scenario file to a result file."""

DEFAULT_METRICS = "cosim.results:summary_metrics"
"""The function reading the peak metrics of a result file."""

MODES = ("product", "zip")

_SWEEP_KEYS = ("name", "base", "mode", "runner", "metrics", "description")
_TOP_TABLES = ("sweep", "fixed", "parameters")
_GRID_TOLERANCE = 1e-9
"""Relative slack (in steps) for ``stop`` to count as lying on a ``start + k*step`` grid."""


@dataclass(frozen=True)
class Case:
    """One case of a sweep.

    Attributes
    ----------
    case_id
        Stable identifier, a readable slug of the varied values plus a short hash
        (see :func:`cosim.batch.case_id.case_id`); names the case's files.
    parameters
        The varied dotted keys and their values, in the sweep file's order.
    overrides
        Every override applied to the base scenario: the ``[fixed]`` table, then
        ``parameters``.
    """

    case_id: str
    parameters: dict[str, Any]
    overrides: dict[str, Any]


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the base scenario and its cases, in a deterministic order.

    Attributes
    ----------
    name, description
        From the ``[sweep]`` table.
    path, base_path
        The sweep file and the (resolved) base scenario file.
    base
        The validated base scenario.
    mode
        ``"product"`` or ``"zip"``.
    runner, metrics
        ``"module:function"`` of the case runner and of the metrics reader.
    parameter_keys
        The varied dotted keys, in file order.
    cases
        Every case, product or zip order.
    """

    name: str
    path: Path
    base_path: Path
    base: Scenario
    mode: str
    runner: str
    metrics: str
    parameter_keys: tuple[str, ...]
    cases: tuple[Case, ...]
    description: str = ""


def scenario_keys() -> dict[str, Any]:
    """Every dotted scenario key (``"train.speed_kmh"``) and its type hint."""
    out: dict[str, Any] = {}
    for section in dataclasses.fields(Scenario):
        section_type = typing.get_type_hints(Scenario)[section.name]
        for name, hint in typing.get_type_hints(section_type).items():
            out[f"{section.name}.{name}"] = hint
    return out


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def expand_range(spec: Mapping[str, Any], key: str, problems: list[str]) -> list[Any]:
    """Values of a ``{start, stop, step}`` or ``{start, stop, num}`` range table.

    Parameters
    ----------
    spec
        The range table.
    key
        Its dotted key, for messages.
    problems
        Problem messages are appended here; the return value is then empty.

    Returns
    -------
    list
        A step range's floats are rounded to the decimals of its start and step as written
        (``{start = 0, stop = 0.3, step = 0.1}``: 0.0, 0.1, 0.2, 0.3 exactly, as the same
        values written as a list).
        Python ints when start, stop and step are all integers, or with ``num`` when start
        and stop are integers and every value is a whole number (``{start = 1, stop = 9,
        num = 5}``: 1, 3, 5, 7, 9); floats otherwise.
    """
    allowed = _RANGE_KEYS
    unknown = sorted(set(spec) - allowed)
    if unknown:
        problems.append(f"parameters.{key}: unknown range keys {unknown} (use start, stop, step "
                        f"or start, stop, num)")
        return []
    if "start" not in spec or "stop" not in spec or ("step" in spec) == ("num" in spec):
        problems.append(f"parameters.{key}: a range needs start, stop and exactly one of step, num")
        return []
    start, stop = spec["start"], spec["stop"]
    if not (_number(start) and _number(stop)):
        problems.append(f"parameters.{key}: range start and stop must be numbers")
        return []
    if "num" in spec:
        num = spec["num"]
        if not isinstance(num, int) or isinstance(num, bool) or not 1 <= num <= MAX_RANGE_VALUES:
            problems.append(f"parameters.{key}: num must be an integer from 1 to "
                            f"{MAX_RANGE_VALUES}, got {num!r}")
            return []
        values = [float(v) for v in np.linspace(start, stop, num)]
        whole = all(isinstance(v, int) and not isinstance(v, bool) for v in (start, stop))
        if whole and all(v == round(v) for v in values):
            return [round(v) for v in values]
        return values
    step = spec["step"]
    if not _number(step) or step == 0 or (stop - start) * step < 0:
        problems.append(f"parameters.{key}: step {step!r} does not lead from {start} to {stop}")
        return []
    count = math.floor((stop - start) / step + _GRID_TOLERANCE) + 1
    if count > MAX_RANGE_VALUES:
        problems.append(f"parameters.{key}: the range gives {count} values, more than "
                        f"{MAX_RANGE_VALUES}: check its step ({step!r})")
        return []
    if all(isinstance(v, int) for v in (start, stop, step)):
        return [start + k * step for k in range(count)]
    digits = _decimals(start, step)
    if digits is None:
        return [float(start + k * step) for k in range(count)]
    # on the decimal grid of start and step as written: 0 + 3·0.1 is 0.3, not
    # 0.30000000000000004 (which would run, and name the case, with the error)
    return [round(float(start + k * step), digits) for k in range(count)]


def _decimals(*numbers: float) -> int | None:
    """The most decimals of ``numbers`` as Python writes them (their shortest repr), or
    None when one needs an exponent."""
    most = 0
    for x in numbers:
        text = repr(float(x))
        if "e" in text or "n" in text:  # 1e-07, inf, nan
            return None
        most = max(most, len(text.partition(".")[2].rstrip("0")))
    return most


def _values(raw: Any, key: str, problems: list[str]) -> list[Any]:
    if isinstance(raw, Mapping):
        values = expand_range(raw, key, problems)
    elif isinstance(raw, list):
        values = list(raw)
    else:
        problems.append(f"parameters.{key}: expected a list of values or a range table, "
                        f"got {type(raw).__name__}")
        return []
    if not values and not any(p.startswith(f"parameters.{key}:") for p in problems):
        problems.append(f"parameters.{key}: no values")
    return values


def expand_cases(
    base: Scenario, fixed: Mapping[str, Any], parameters: Mapping[str, Sequence[Any]], mode: str
) -> tuple[Case, ...]:
    """The cases of a sweep, product or zip of the parameter values in file order.

    Raises
    ------
    ConfigurationError
        Two cases with the same values (their ids would collide).
    """
    keys = list(parameters)
    columns = [list(parameters[k]) for k in keys]
    rows = zip(*columns, strict=True) if mode == "zip" else itertools.product(*columns)
    cases = []
    for row in rows:
        varied = dict(zip(keys, row, strict=True))
        overrides = {**fixed, **varied}
        cases.append(Case(case_id(base, overrides, varied), varied, overrides))
    seen: dict[str, Case] = {}
    duplicates = []
    for case in cases:
        if case.case_id in seen:
            duplicates.append(f"parameters: the values {case.parameters} appear twice")
        seen[case.case_id] = case
    if duplicates:
        raise ConfigurationError(duplicates, "sweep")
    return tuple(cases)


_RANGE_KEYS = frozenset({"start", "stop", "step", "num"})

MAX_RANGE_VALUES = 10_000
"""Most values one range may give (a step typed with a few zeros too many would otherwise
build millions of cases before anything is reported)."""

MAX_CASES = 100_000
"""Most cases a sweep may have."""


def _dotted(table: Mapping[str, Any], known: Mapping[str, Any], prefix: str = ""
            ) -> dict[str, Any]:
    """``table`` with nested tables that are not values joined into dotted keys: an
    unquoted ``train.speed_kmh = [80, 100]`` is, in TOML, the table ``train`` holding
    ``speed_kmh``, and means the key ``"train.speed_kmh"``. A table under a scenario key,
    or one of range keys only (``{start, stop, step}``), is a value and kept."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = prefix + str(key)
        if (isinstance(value, Mapping) and name not in known and value
                and not set(value) <= _RANGE_KEYS):
            out.update(_dotted(value, known, name + "."))
        else:
            out[name] = value
    return out


def _check_keys(table: Mapping[str, Any], where: str, known: Mapping[str, Any],
                problems: list[str]) -> None:
    for key in table:
        if key not in known:
            problems.append(f"{where}.{key}: not a scenario key (section.key, e.g. "
                            f"train.speed_kmh)")


def parse_sweep(data: Mapping[str, Any], path: Path) -> Sweep:
    """Validate a parsed sweep table; ``path`` locates the base scenario.

    Raises
    ------
    ConfigurationError
        Every problem of the sweep table at once, or the base scenario's problems.
    """
    problems: list[str] = []
    for table in data:
        if table not in _TOP_TABLES:
            problems.append(f"{table}: unknown table (known: {', '.join(_TOP_TABLES)})")
    head = data.get("sweep", {})
    fixed = data.get("fixed", {})
    params = data.get("parameters", {})
    for name, table in (("sweep", head), ("fixed", fixed), ("parameters", params)):
        if not isinstance(table, Mapping):
            problems.append(f"{name}: expected a table")
    if problems:
        raise ConfigurationError(problems, str(path))
    for key in head:
        if key not in _SWEEP_KEYS:
            problems.append(f"sweep.{key}: unknown key (known keys: {', '.join(_SWEEP_KEYS)})")
    for key in ("name", "base"):
        if key not in head:
            problems.append(f"sweep.{key}: required key missing")
        elif not isinstance(head[key], str) or not head[key]:
            problems.append(f"sweep.{key}: expected a non-empty string")
    mode = head.get("mode", "product")
    if mode not in MODES:
        problems.append(f"sweep.mode: must be one of {', '.join(MODES)}; got {mode!r}")
    for key in ("runner", "metrics", "description"):
        if key in head and not isinstance(head[key], str):
            problems.append(f"sweep.{key}: expected a string")
    for key in ("runner", "metrics"):
        if isinstance(head.get(key), str) and ":" not in head[key]:
            problems.append(f"sweep.{key}: expected 'module:function', got {head[key]!r}")
    known = scenario_keys()
    fixed, params = _dotted(fixed, known), _dotted(params, known)
    _check_keys(fixed, "fixed", known, problems)
    _check_keys(params, "parameters", known, problems)
    if not params:
        problems.append("parameters: at least one parameter to vary is needed")
    overlap = sorted(set(fixed) & set(params))
    if overlap:
        problems.append(f"fixed: keys {overlap} are also varied in [parameters]")
    values = {key: _values(raw, key, problems) for key, raw in params.items()}
    count = math.prod(len(v) for v in values.values()) if mode == "product" else max(
        (len(v) for v in values.values()), default=0)
    if count > MAX_CASES:
        problems.append(f"parameters: {count} cases, more than {MAX_CASES}")
    if mode == "zip" and len({len(v) for v in values.values()}) > 1:
        counts = ", ".join(f"{k}: {len(v)}" for k, v in values.items())
        problems.append(f"parameters: mode 'zip' needs equally many values ({counts})")
    if problems:
        raise ConfigurationError(problems, str(path))
    base_path = (path.parent / head["base"]).resolve()
    base = load_scenario(base_path)
    return Sweep(
        name=head["name"],
        path=path,
        base_path=base_path,
        base=base,
        mode=mode,
        runner=head.get("runner", DEFAULT_RUNNER),
        metrics=head.get("metrics", DEFAULT_METRICS),
        parameter_keys=tuple(params),
        cases=expand_cases(base, fixed, values, mode),
        description=head.get("description", ""),
    )


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep TOML file (see the module docstring for its layout).

    Raises
    ------
    ConfigurationError
        The file is missing, not TOML, or has problems (all listed at once).
    """
    path = Path(path)
    data = read_toml(path, "sweep")
    return parse_sweep(data, path)
