"""What a run file records about its run: scenario, record, solver, software versions."""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from importlib import metadata as _importlib_metadata

SOFTWARE = ("cosim", "numpy", "scipy", "h5py", "fmpy")
"""Packages whose versions every run file records (root attributes ``version_<name>``)."""


def software_versions() -> dict[str, str]:
    """Installed versions of :data:`SOFTWARE`; ``"not installed"`` for a missing package."""
    out = {}
    for name in SOFTWARE:
        try:
            out[name] = _importlib_metadata.version(name)
        except _importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def utc_now() -> str:
    """The current UTC time in ISO 8601 (seconds)."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


@dataclass(frozen=True)
class RunMetadata:
    """Description of a run, stored as root attributes of its run file.

    Attributes
    ----------
    scenario_toml
        The scenario file's text.
    record_label
        Ground-motion record shown on every figure and summary: the motion's
        :attr:`~cosim.ground_motion.GroundMotion.display_label`, i.e. the event line of the
        first AT2 file without its component (``"Managua Nicaragua-02, 12/23/1972, Managua
        ESSO"``) or the synthetic motion's label with its seed (``"SYNTHETIC Managua-like
        M5.2 motion (Clough-Penzien filtered noise), seed 1972"``), followed by
        ``", scaled ×F"`` for a scale factor F ≠ 1. ``"none"`` for a run without earthquake.
    solver
        ``"cosim"`` or ``"monolithic"``.
    step_s
        Macro step [s].
    record_synthetic
        True when the record is generated; outputs then label it synthetic.
    case
        Analysis case: ``"train-only"``, ``"ec8-mass"`` or ``"coupled"``.
    earthquake_start_s
        Earthquake start time relative to the first vehicle entering the bridge [s], or
        ``None`` for a run without earthquake.
    name
        Scenario name.
    extra
        Further root attributes (str, int, float or bool values).
    """

    scenario_toml: str
    record_label: str
    solver: str
    step_s: float
    record_synthetic: bool = False
    case: str = ""
    earthquake_start_s: float | None = None
    name: str = ""
    extra: dict[str, str | int | float | bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.solver not in ("cosim", "monolithic"):
            raise ValueError(f"solver must be 'cosim' or 'monolithic', not {self.solver!r}")
        if not self.step_s > 0:
            raise ValueError(f"step_s must be positive, not {self.step_s}")

    def attributes(self) -> dict[str, str | int | float | bool]:
        """Root attributes of this metadata (without format, status and timing)."""
        attrs: dict[str, str | int | float | bool] = {
            "scenario_toml": self.scenario_toml,
            "record_label": self.record_label,
            "record_synthetic": bool(self.record_synthetic),
            "solver": self.solver,
            "step_s": float(self.step_s),
            "case": self.case,
            "name": self.name,
        }
        if self.earthquake_start_s is not None:
            attrs["earthquake_start_s"] = float(self.earthquake_start_s)
        for key, version in software_versions().items():
            attrs[f"version_{key}"] = version
        attrs.update(self.extra)
        return attrs
