"""The bridge of a scenario: the calibrated paper bridge with the scenario's geometry.

The paper bridge (``bridge_fmu/data/paper_bridge.toml``, documented in ``docs/bridge.md``)
supplies the sections, materials, piers and supports; the scenario's ``[bridge]`` table sets
the radius, the spans, the chord azimuth and the cracked-stiffness factor, and ``[track]``
the cant. The same data build the in-process :class:`~bridge_fmu.model.BridgeModel` and the
parameter file handed to the bridge FMU, so both solvers see one bridge.
"""

from __future__ import annotations

import copy
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from bridge_fmu.parameters import BridgeParameters
from cosim.errors import ConfigurationError
from cosim.scenario.config import Scenario
from cosim.scenario.toml_writer import toml_value


def paper_bridge_data() -> dict[str, Any]:
    """The nested dictionary of the calibrated paper bridge's parameter file."""
    ref = resources.files("bridge_fmu") / "data" / "paper_bridge.toml"
    return tomllib.loads(ref.read_text(encoding="utf-8"))


def start_azimuth_deg(chord_azimuth_deg: float, length_m: float, radius_m: float) -> float:
    """Heading of the deck axis at its start [deg, clockwise from North] for a left-hand
    circular deck whose chord has azimuth ``chord_azimuth_deg``.

    The heading turns by L/R over the deck (dψ/dσ = −1/R), so the chord, parallel to the
    tangent at mid-length, lies L/(2R) to the left of the start tangent.
    """
    return chord_azimuth_deg + math.degrees(length_m / (2.0 * radius_m))


def bridge_data(scenario: Scenario) -> dict[str, Any]:
    """The bridge parameter data of ``scenario`` (layout of ``paper_bridge.toml``).

    Raises
    ------
    ConfigurationError
        The scenario has a different number of spans than the paper bridge (its piers
        stand on the span boundaries and cannot be placed otherwise).
    """
    data = copy.deepcopy(paper_bridge_data())
    b = scenario.bridge
    spans = list(b.spans_m)
    paper_spans = data["geometry"]["spans"]
    if len(spans) != len(paper_spans):
        raise ConfigurationError(
            [f"bridge.spans_m: the bridge model has {len(paper_spans)} spans on its piers, "
             f"the scenario gives {len(spans)}"], "scenario bridge")
    data["geometry"].update(
        radius=float(b.radius_m), spans=spans, cant=float(scenario.track.cant_rad),
        azimuth0_deg=start_azimuth_deg(b.azimuth_deg, sum(spans), b.radius_m))
    data["cracked_stiffness"] = {"pier_flexure": float(b.cracked_factor),
                                 "deck_torsion": float(b.cracked_factor)}
    return data


def bridge_parameters(scenario: Scenario) -> BridgeParameters:
    """The :class:`BridgeParameters` of ``scenario`` (see :func:`bridge_data`)."""
    return BridgeParameters.from_dict(bridge_data(scenario), name=f"{scenario.scenario.name}")


def _inline(table: dict[str, Any]) -> str:
    return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in table.items()) + " }"


def _table_lines(prefix: str, table: dict[str, Any]) -> list[str]:
    scalars = {k: v for k, v in table.items() if not isinstance(v, (dict, list))
               or (isinstance(v, list) and not (v and isinstance(v[0], dict)))}
    lines = [f"[{prefix}]"] if prefix else []
    for key, value in scalars.items():
        text = _inline(value) if isinstance(value, dict) else toml_value(value)
        lines.append(f"{key} = {text}")
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            lines += _table_lines(name, value)
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for item in value:
                lines.append(f"[[{name}]]")
                lines += [f"{k} = {_inline(v) if isinstance(v, dict) else toml_value(v)}"
                          for k, v in item.items()]
    return lines


def write_bridge_file(data: dict[str, Any], path: str | Path) -> Path:
    """Write bridge parameter data as a TOML file :meth:`BridgeParameters.from_toml` reads."""
    path = Path(path)
    header = "# Bridge parameters of a cosim run (paper bridge with the scenario's geometry)"
    path.write_text("\n".join([header, *_table_lines("", data)]) + "\n", encoding="utf-8")
    return path
