"""Sweep files: parameter expansion, validation, stable case ids and case scenario files."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.batch.case_id import case_id, slug
from cosim.batch.sweep import expand_range, load_sweep, parse_sweep
from cosim.errors import ConfigurationError
from cosim.paths import REPO_ROOT
from cosim.scenario.config import load_scenario, to_dict
from cosim.scenario.toml_writer import dumps_tables

EXAMPLES = REPO_ROOT / "examples"
PAPER = EXAMPLES / "paper.toml"


def _sweep(tmp_path: Path, text: str):
    path = tmp_path / "sweep.toml"
    path.write_text(f'[sweep]\nname = "s"\nbase = "{PAPER}"\n{text}', encoding="utf-8")
    return load_sweep(path)


def test_product_runs_every_combination_in_file_order(tmp_path):
    """2 × 3 values give 6 cases, the last parameter varying fastest (itertools.product)."""
    sweep = _sweep(tmp_path, '[parameters]\n"train.speed_kmh" = [100, 120]\n'
                             '"earthquake.start_s" = [0.54, 3.11, 5.67]\n')
    got = [(c.parameters["train.speed_kmh"], c.parameters["earthquake.start_s"])
           for c in sweep.cases]
    assert got == [(100, 0.54), (100, 3.11), (100, 5.67), (120, 0.54), (120, 3.11), (120, 5.67)]
    assert sweep.parameter_keys == ("train.speed_kmh", "earthquake.start_s")


def test_zip_pairs_values_element_wise(tmp_path):
    sweep = _sweep(tmp_path, 'mode = "zip"\n[parameters]\n"train.speed_kmh" = [100, 120, 140]\n'
                             '"earthquake.scale" = [0.5, 1.0, 1.5]\n')
    got = [tuple(c.parameters.values()) for c in sweep.cases]
    assert got == [(100, 0.5), (120, 1.0), (140, 1.5)]


def test_fixed_overrides_apply_to_every_case_but_do_not_vary(tmp_path):
    sweep = _sweep(tmp_path, '[fixed]\n"solver.step_s" = 0.005\n'
                             '[parameters]\n"train.speed_kmh" = [100, 120]\n')
    assert all(c.overrides["solver.step_s"] == 0.005 for c in sweep.cases)
    assert all(list(c.parameters) == ["train.speed_kmh"] for c in sweep.cases)


def test_unquoted_dotted_keys_mean_the_scenario_keys(tmp_path):
    """Unquoted, ``train.speed_kmh = [...]`` is the TOML table ``train`` holding
    ``speed_kmh``: the sweep reads it as the key "train.speed_kmh", ranges and [fixed]
    included, and gets the cases (ids included) of the quoted file. It had been refused
    with "parameters.train: not a scenario key" and a false overlap of [fixed] and
    [parameters]."""
    quoted = _sweep(tmp_path, '[fixed]\n"train.vehicles" = 1\n[parameters]\n'
                              '"train.speed_kmh" = [80, 100]\n'
                              '"earthquake.start_s" = { start = 0, stop = 1, step = 0.5 }\n')
    bare = _sweep(tmp_path, '[fixed]\ntrain.vehicles = 1\n[parameters]\n'
                            'train.speed_kmh = [80, 100]\n'
                            'earthquake.start_s = { start = 0, stop = 1, step = 0.5 }\n')
    assert [c.case_id for c in bare.cases] == [c.case_id for c in quoted.cases]
    assert len(bare.cases) == 6 and bare.parameter_keys == quoted.parameter_keys
    with pytest.raises(ConfigurationError, match=r"parameters\.train\.speed: not a scenario"):
        _sweep(tmp_path, "[parameters]\ntrain.speed = [80]\n")


def test_step_range_includes_stop_on_the_grid_and_keeps_integers():
    """80..200 by 20 is seven integer speeds; a float grid stops at the last point ≤ stop."""
    problems: list[str] = []
    assert expand_range({"start": 80, "stop": 200, "step": 20}, "k", problems) == [
        80, 100, 120, 140, 160, 180, 200]
    # 0.1 steps accumulate rounding: the grid start + k·step must still reach 0.3, and the
    # values are those written as a list (3·0.1 is 0.30000000000000004 in binary, which
    # had been the case's value and given it another id than 0.3 written in a list)
    floats = expand_range({"start": 0.0, "stop": 0.3, "step": 0.1}, "k", problems)
    assert floats == [0.0, 0.1, 0.2, 0.3]
    assert expand_range({"start": 0.0, "stop": 0.35, "step": 0.1}, "k", problems)[-1] == 0.3
    assert expand_range({"start": 0.05, "stop": 0.3, "step": 0.05}, "k", problems) == [
        0.05, 0.1, 0.15, 0.2, 0.25, 0.3]
    # a step written with an exponent is left as computed
    assert expand_range({"start": 0.0, "stop": 3e-7, "step": 1e-7}, "k", problems) == [
        0.0, 1e-7, 2 * 1e-7, 3 * 1e-7]
    assert problems == []


def test_a_range_of_too_many_values_is_refused_at_once(tmp_path):
    """A step with a few zeros too many (2e8 values) is reported with the count at load time
    (building the cases had run for minutes); so is a product of over 100 000 cases."""
    problems: list[str] = []
    assert expand_range({"start": 80, "stop": 100, "step": 1e-7}, "k", problems) == []
    assert problems == ["parameters.k: the range gives 200000001 values, more than 10000: "
                        "check its step (1e-07)"]
    with pytest.raises(ConfigurationError, match="120000 cases, more than 100000"):
        _sweep(tmp_path, '[parameters]\n"train.speed_kmh" = { start = 1, stop = 400, num = 400 }'
                         '\n"earthquake.start_s" = { start = 0, stop = 2.99, step = 0.01 }\n')


def test_linspace_range_matches_numpy():
    problems: list[str] = []
    got = expand_range({"start": 0.5, "stop": 1.5, "num": 5}, "k", problems)
    assert got == list(np.linspace(0.5, 1.5, 5))
    assert problems == []


def test_a_whole_number_linspace_of_integers_stays_integer(tmp_path):
    """{start = 1, stop = 9, num = 5} is 1, 3, 5, 7, 9 as ints, so an integer key such as
    train.vehicles takes it (as floats every case failed: "expected an integer, got float");
    integers that do not divide evenly stay floats."""
    problems: list[str] = []
    got = expand_range({"start": 1, "stop": 9, "num": 5}, "k", problems)
    assert got == [1, 3, 5, 7, 9] and all(type(v) is int for v in got)
    assert expand_range({"start": 1, "stop": 2, "num": 3}, "k", problems) == [1.0, 1.5, 2.0]
    assert problems == []
    path = tmp_path / "sweep.toml"
    path.write_text(f'[sweep]\nname = "n"\nbase = "{PAPER}"\n'
                    '[parameters]\n"train.vehicles" = {start = 1, stop = 3, num = 3}\n',
                    encoding="utf-8")
    sweep = load_sweep(path)
    for case in sweep.cases:
        load_scenario(PAPER).with_overrides(case.overrides)  # an int: accepted
    assert [c.overrides["train.vehicles"] for c in sweep.cases] == [1, 2, 3]


def test_every_problem_of_a_sweep_file_is_reported_at_once(tmp_path):
    data = {
        "sweep": {"name": "s", "base": str(PAPER), "mode": "diagonal", "colour": "red",
                  "runner": "no_colon"},
        "fixed": {"train.wheels": 8},
        "parameters": {
            "train.speed_kmh": {"start": 80, "stop": 200},
            "bridge.radius_m": "wide",
            "earthquake.scale": {"start": 1, "stop": 0, "step": 0.5},
            "nosection": [1],
        },
        "extra": {},
    }
    with pytest.raises(ConfigurationError) as err:
        parse_sweep(data, tmp_path / "s.toml")
    assert any(p.startswith("extra: unknown table") for p in err.value.problems)
    # the table problem stops the rest; without it, every other problem shows
    del data["extra"]
    with pytest.raises(ConfigurationError) as err:
        parse_sweep(data, tmp_path / "s.toml")
    problems = err.value.problems
    assert len(problems) == 8, problems
    for fragment in ("sweep.mode", "sweep.colour", "sweep.runner", "fixed.train.wheels",
                     "parameters.train.speed_kmh", "parameters.bridge.radius_m",
                     "parameters.earthquake.scale", "parameters.nosection"):
        assert any(p.startswith(fragment) for p in problems), fragment


def test_zip_of_unequal_lengths_is_refused(tmp_path):
    with pytest.raises(ConfigurationError, match="equally many values"):
        _sweep(tmp_path, 'mode = "zip"\n[parameters]\n"train.speed_kmh" = [100, 120]\n'
                         '"earthquake.scale" = [0.5]\n')


def test_values_a_scenario_rejects_do_not_fail_the_sweep_file(tmp_path):
    """A negative speed is the case's problem: it fails alone when it runs."""
    sweep = _sweep(tmp_path, '[parameters]\n"train.speed_kmh" = [120, -5]\n')
    assert len(sweep.cases) == 2


def test_example_sweeps_hold_the_paper_timings_and_the_speed_range():
    timing = load_sweep(EXAMPLES / "sweep-timing.toml")
    starts = [c.parameters["earthquake.start_s"] for c in timing.cases]
    assert {0.54, 3.11, 5.67} <= set(starts) and len(starts) > 3
    assert timing.base == load_scenario(PAPER)
    speed = load_sweep(EXAMPLES / "sweep-speed.toml")
    speeds = [c.parameters["train.speed_kmh"] for c in speed.cases]
    assert speeds[0] == 80 and speeds[-1] == 200 and len(speeds) == 7


def test_case_ids_are_stable_readable_and_distinct(monkeypatch):
    base = load_scenario(PAPER)
    a = case_id(base, {"train.speed_kmh": 120}, {"train.speed_kmh": 120})
    assert a == case_id(base, {"train.speed_kmh": 120.0}, {"train.speed_kmh": 120.0})
    assert a.startswith("speed_kmh-120-")
    assert a != case_id(base, {"train.speed_kmh": 140}, {"train.speed_kmh": 140})
    other_base = base.with_overrides({"bridge.damping_ratio": 0.05})
    assert a != case_id(other_base, {"train.speed_kmh": 120}, {"train.speed_kmh": 120})
    assert slug({"earthquake.files": ["a/b.AT2", "c d"]}) == "files-a_b.AT2_c_d"
    # another version of the models: the same case gets another id (results of earlier
    # models are not taken for current ones when a sweep is run again)
    # an override equal to the base value changes nothing: the same case, the same id
    # (a [fixed] line repeating the base had given every case another id)
    assert base.train.vehicles == 10
    assert a == case_id(base, {"train.speed_kmh": 120, "train.vehicles": 10},
                        {"train.speed_kmh": 120})
    assert a != case_id(base, {"train.speed_kmh": 120, "train.vehicles": 9},
                        {"train.speed_kmh": 120})
    monkeypatch.setattr(cosim, "__version__", "0.0.0")
    assert a != case_id(base, {"train.speed_kmh": 120}, {"train.speed_kmh": 120})


def test_case_ids_do_not_change_between_loads(tmp_path):
    first = _sweep(tmp_path, '[parameters]\n"earthquake.start_s" = [0.54, 3.11]\n')
    second = _sweep(tmp_path, '[parameters]\n"earthquake.start_s" = [0.54, 3.11]\n')
    assert [c.case_id for c in first.cases] == [c.case_id for c in second.cases]


def test_written_scenario_reads_back_as_the_same_scenario(tmp_path):
    """The TOML writer round-trips a scenario through tomllib and the validator."""
    scenario = load_scenario(PAPER).with_overrides(
        {"train.speed_kmh": 160.0, "earthquake.files": ["x.AT2", "y.AT2", 'z "q".AT2'],
         "earthquake.record": "files", "bridge.cutoff_hz": 30.0, "solver.implicit": False})
    path = tmp_path / "case.toml"
    path.write_text(dumps_tables(to_dict(scenario), header="a header\nof two lines"))
    assert load_scenario(path) == scenario
    assert tomllib.loads(path.read_text())["earthquake"]["files"][2] == 'z "q".AT2'
