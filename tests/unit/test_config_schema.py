"""The configuration loader reports every problem at once, each with its key."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from cosim.config_schema import field, load_dataclass, one_of, positive
from cosim.errors import ConfigurationError


@dataclass(frozen=True)
class Inner:
    radius_m: float = field(750.0, check=positive)
    spans_m: tuple[float, ...] = field((36.0, 45.0))


@dataclass(frozen=True)
class Outer:
    name: str = field()
    speed_kmh: float = field(120.0, check=positive)
    vehicles: int = field(10, check=positive)
    solver: str = field("cosim", check=one_of("cosim", "monolithic"))
    start_s: float | None = field(None)
    inner: Inner = field(Inner())

    def problems(self) -> list[str]:
        return [] if sum(self.inner.spans_m) < 1000 else ["inner.spans_m: too long"]


def test_valid_table_builds_the_dataclass():
    cfg = load_dataclass(Outer, {"name": "a", "vehicles": 3, "inner": {"spans_m": [1, 2.5]}})
    assert cfg.vehicles == 3 and cfg.inner.spans_m == (1.0, 2.5) and cfg.speed_kmh == 120.0
    assert cfg.start_s is None


def test_every_problem_is_listed_with_its_key():
    data = {
        "speed_kmh": -5,
        "vehicles": "ten",
        "solver": "magic",
        "colour": "red",
        "inner": {"radius_m": 0.0, "spans_m": [1, "x"], "bogus": 1},
    }
    with pytest.raises(ConfigurationError) as err:
        load_dataclass(Outer, data, context="s.toml")
    problems = err.value.problems
    joined = "\n".join(problems)
    for key in ("name: required", "speed_kmh: must be positive", "vehicles: expected an integer",
                "solver: must be one of", "colour: unknown key", "inner.radius_m: must be pos",
                "inner.spans_m[1]: expected a number", "inner.bogus: unknown key"):
        assert key in joined
    assert len(problems) == 8
    assert str(err.value).startswith("s.toml: 8 problems")


def test_cross_field_check_runs_after_fields_parse():
    with pytest.raises(ConfigurationError, match="too long"):
        load_dataclass(Outer, {"name": "a", "inner": {"spans_m": [600, 600]}})


def test_booleans_are_not_numbers():
    with pytest.raises(ConfigurationError, match="speed_kmh: expected a number"):
        load_dataclass(Outer, {"name": "a", "speed_kmh": True})
