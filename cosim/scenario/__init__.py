"""Train–bridge seismic scenarios: configuration files and (later) their assembly into runs."""

from cosim.scenario.config import CASES, Scenario, load_scenario

__all__ = ["CASES", "Scenario", "load_scenario"]
