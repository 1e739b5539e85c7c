"""Bad scenario files: one error listing every problem, each with its key; nothing starts.

Validation (``cosim.config_schema.load_dataclass``) collects every field's own problems
(unknown keys, wrong types, impossible values) and the cross-field checks (spans against the
length, modal options, record files) in one list; a cross-field check that involves a field
which failed is left out, since that field's own message says what is wrong.
"""

from __future__ import annotations

import pytest

from cosim.cli import main
from cosim.errors import ConfigurationError
from cosim.scenario import load_scenario

FIELD_FAULTS = """
[scenario]
name = "bad"
colour = "red"
[bridge]
radius_m = -750.0
damping_ratio = "two percent"
[train]
speed_kmh = -10.0
vehicles = 2.5
contact = "glue"
friction = 1.5
[solver]
step_s = 0.0
max_iterations = 0
[outputs]
directory = "x"
"""
EXPECTED = {
    "outputs": "unknown key",
    "scenario.colour": "unknown key",
    "bridge.radius_m": "must be positive (inf: straight), got -750.0",
    "bridge.damping_ratio": "expected a number, got str 'two percent'",
    "train.vehicles": "expected an integer, got float 2.5",
    "train.speed_kmh": "must be positive, got -10.0",
    "train.contact": "must be one of rigid, hertz; got 'glue'",
    "train.friction": "must lie in (0.0, 1.0], got 1.5",
    "solver.step_s": "must lie in [1e-05, 0.05], got 0.0",
    "solver.max_iterations": "must be positive, got 0",
}


def test_every_field_problem_is_listed_once_with_its_key(tmp_path):
    """Ten faults of the three kinds in one file: one ConfigurationError with exactly ten
    problems, each starting with its key and giving the reason and the value found."""
    path = tmp_path / "bad.toml"
    path.write_text(FIELD_FAULTS)
    with pytest.raises(ConfigurationError) as info:
        load_scenario(path)
    problems = info.value.problems
    assert len(problems) == len(EXPECTED), problems
    for key, reason in EXPECTED.items():
        matching = [p for p in problems if p.startswith(f"{key}: ")]
        assert len(matching) == 1 and reason in matching[0], (key, problems)
    assert str(path) in str(info.value) and "10 problems" in str(info.value)


def test_cross_field_problems_are_listed_together(tmp_path):
    """Spans summing to 81 m on a 207 m deck, a modal integrator without a mode count or
    cut-off, and record = 'files' with one file: three problems in one error."""
    path = tmp_path / "cross.toml"
    path.write_text('[scenario]\nname = "x"\n'
                    '[bridge]\nspans_m = [36.0, 45.0]\nlength_m = 207.0\nintegrator = "modal"\n'
                    '[earthquake]\nrecord = "files"\nfiles = ["a.AT2"]\n')
    with pytest.raises(ConfigurationError) as info:
        load_scenario(path)
    problems = info.value.problems
    assert len(problems) == 3, problems
    assert any(p.startswith("bridge.spans_m: spans sum to 81 m but bridge.length_m is 207 m")
               for p in problems)
    assert any(p.startswith("bridge.integrator: 'modal' needs") for p in problems)
    assert any(p.startswith("earthquake.files: three component files") for p in problems)


def test_cosim_run_refuses_the_file_before_anything_starts(tmp_path, capsys):
    """``cosim run`` on the bad file: exit status 2, the ten problems on standard error, and
    no output folder is created."""
    path = tmp_path / "bad.toml"
    path.write_text(FIELD_FAULTS)
    out = tmp_path / "results"
    code = main(["run", str(path), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "10 problems" in err
    assert all(key in err for key in EXPECTED)
    assert not out.exists()
