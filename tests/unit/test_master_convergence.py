"""Convergence measures: one measure (and scale) per coupled input, overlaps refused, empty
selections warned about; the project's own measure sets fit these rules."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from cosim.master.convergence import ConvergenceCheck, ConvergenceMeasure
from cosim.monolithic.comparison import coupling_measures
from cosim.monolithic.train_setup import train_connections
from cosim.scenario.config import load_scenario
from cosim.study.cosim_backend import connections, measures, scheme
from cosim.study.setup import plan_run

ROOT = Path(__file__).resolve().parents[2]


def test_overlapping_measures_are_refused_naming_both_and_the_inputs():
    """'*' and 'bridge.*' both select bridge.F and bridge.G: one shared scale cannot be
    either measure's, so the check is refused, naming the measures and the inputs."""
    names = ["bridge.F", "bridge.G", "veh.u"]
    with pytest.raises(ConfigurationError) as info:
        ConvergenceCheck([ConvergenceMeasure("absolute", 1e-6, "*", 1.0),
                          ConvergenceMeasure("absolute", 1e-6, "bridge.*", 1e4)], names)
    assert info.value.problems == [
        "convergence measures 1 on '*' and 2 on 'bridge.*' both select 'bridge.F', "
        "'bridge.G': every input takes one measure (one scale)"]


def test_overlap_lists_a_few_inputs_and_counts_the_rest():
    """Two measures on the same pattern overlap on every input; the message lists three."""
    names = [f"a.u{k}" for k in range(5)]
    with pytest.raises(ConfigurationError, match=r"'a\.u0', 'a\.u1', 'a\.u2' and 2 more"):
        ConvergenceCheck([ConvergenceMeasure("absolute", 1e-6, "a.*"),
                          ConvergenceMeasure("relative", 1e-6, "a.*")], names)


def test_a_measure_selecting_nothing_warns_and_always_holds(caplog):
    """A pattern matching no input ('brige.*', a typo) is logged as a warning naming it;
    its value is 0 and the inputs fall to the default measure."""
    with caplog.at_level(logging.WARNING, logger="cosim.master.convergence"):
        check = ConvergenceCheck([ConvergenceMeasure("absolute", 1e-6, "brige.*", 1e4)],
                                 ["bridge.F"], ConvergenceMeasure("absolute", 1e-3))
    assert ("convergence measure on 'brige.*' selects no coupled Real input (always holds)"
            in caplog.text)
    assert check.values(np.zeros(1), np.ones(1)) == [0.0, 1.0]
    assert not check.converged([0.0, 1.0])


def _targets(specs) -> list[str]:
    return [f"{c.target_component}.{c.target_variable}" for c in specs]


@pytest.mark.parametrize("n_vehicles", [1, 3])
def test_project_measure_sets_select_disjoint_non_empty_inputs(n_vehicles, caplog):
    """The study's measures (cosim.study.cosim_backend) and the monolithic comparison's
    (cosim.monolithic.comparison) on their systems' inputs: no overlap, nothing empty."""
    with caplog.at_level(logging.WARNING, logger="cosim.master.convergence"):
        study = ConvergenceCheck(measures(1e-6), _targets(connections(n_vehicles)))
        comparison = ConvergenceCheck(coupling_measures(1e-6),
                                      _targets(train_connections(n_vehicles)))
    assert caplog.text == ""
    assert all(len(idx) for idx in study.indices[:5])
    assert all(len(idx) for idx in comparison.indices[:5])


def test_the_study_measures_nothing_it_does_not_couple(caplog):
    """The study's ec8-mass case has no vehicle: its scheme carries none of the four
    measures (which would select nothing and each run would log a warning); the ground
    inputs take the default measure. The coupled case has five (forces; rail
    displacements, velocities, accelerations; the rail's yaw)."""
    scenario = load_scenario(ROOT / "examples" / "quick.toml")
    ec8 = scheme(plan_run(scenario, "ec8-mass"))
    coupled = scheme(plan_run(scenario, "coupled"))
    assert ec8.measures == [] and len(coupled.measures) == 5
    with caplog.at_level(logging.WARNING, logger="cosim.master.convergence"):
        check = ConvergenceCheck(ec8.measures, _targets(connections(0)),
                                 ConvergenceMeasure("absolute", 1e-6))
    assert caplog.text == ""
    assert [len(idx) for idx in check.indices] == [3]
