"""Scenario files: the shipped examples load; bad files list every problem with its key."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from cosim.paths import REPO_ROOT
from cosim.scenario import load_scenario


def test_paper_example_loads_with_the_paper_values():
    sc = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    assert sc.bridge.spans_m == (36.0, 45.0, 45.0, 45.0, 36.0)
    assert sc.train.vehicles == 10
    assert sc.speed_mps == pytest.approx(33.333, abs=1e-3)


def test_impossible_scenario_lists_every_problem(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[scenario]\nname = "x"\ncolour = "red"\n'
        "[bridge]\nradius_m = -750\nspans_m = [36, 45]\n"
        '[train]\nspeed_kmh = -10\nvehicles = "ten"\n'
        '[solver]\nkind = "magic"\n'
    )
    with pytest.raises(ConfigurationError) as err:
        load_scenario(bad)
    text = str(err.value)
    for key in ("scenario.colour", "bridge.radius_m", "train.speed_kmh", "train.vehicles",
                "solver.kind"):
        assert key in text
    assert str(bad) in text


def test_spans_must_sum_to_the_length(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[scenario]\nname = "x"\n[bridge]\nspans_m = [36, 45]\nlength_m = 207\n')
    with pytest.raises(ConfigurationError, match="spans sum to 81 m"):
        load_scenario(f)


def test_overrides_are_validated():
    sc = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    assert sc.with_overrides({"train.speed_kmh": 160.0}).train.speed_kmh == 160.0
    with pytest.raises(ConfigurationError, match=r"train\.speed_kmh"):
        sc.with_overrides({"train.speed_kmh": -1.0})


def test_invalid_toml_names_the_file(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text("[scenario\nname=")
    with pytest.raises(ConfigurationError, match="not valid TOML"):
        load_scenario(f)


def test_run_duration_is_optional_and_must_be_positive(tmp_path):
    """``solver.duration_s`` defaults to None (the whole passage) and refuses values ≤ 0."""
    sc = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    assert sc.solver.duration_s is None
    assert sc.with_overrides({"solver.duration_s": 2.5}).solver.duration_s == 2.5
    with pytest.raises(ConfigurationError, match=r"solver\.duration_s"):
        sc.with_overrides({"solver.duration_s": -1.0})


def test_unset_puts_optional_values_back_at_their_defaults():
    """``--unset`` (``with_overrides(unset=...)``): a value the scenario file sets goes
    back to its default (--set could only replace it); unknown keys and keys without a
    default are refused, each named."""
    quick = load_scenario(REPO_ROOT / "examples" / "quick.toml")
    assert quick.solver.duration_s is not None
    whole = quick.with_overrides({}, unset=["solver.duration_s"])
    assert whole.solver.duration_s is None
    both = quick.with_overrides({"train.vehicles": 3}, unset=["solver.duration_s",
                                                              "train.vehicle_fmu"])
    assert both.train.vehicles == 3 and both.solver.duration_s is None
    with pytest.raises(ConfigurationError) as err:
        quick.with_overrides({}, unset=["solver.duraton_s", "scenario.name", "solver",
                                        "colour.x"])
    text = str(err.value)
    for key in ("solver.duraton_s: unknown key", "scenario.name: has no default",
                "solver: unknown key", "colour.x: unknown key"):
        assert key in text


def test_quick_example_loads_with_a_short_window():
    sc = load_scenario(REPO_ROOT / "examples" / "quick.toml")
    assert sc.train.vehicles == 2
    assert sc.solver.duration_s is not None and sc.solver.duration_s <= 5.0


def test_field_and_cross_field_problems_come_in_one_list(tmp_path):
    """A negative radius and spans that do not sum to the length are both reported at once;
    a cross-field check involving a field that failed is left out (no spurious message)."""
    f = tmp_path / "s.toml"
    f.write_text('[scenario]\nname = "x"\n[bridge]\nradius_m = -1\nspans_m = [36, 45]\n'
                 '[train]\nspeed_kmh = -3\n')
    with pytest.raises(ConfigurationError) as err:
        load_scenario(f)
    problems = err.value.problems
    assert any(p.startswith("bridge.radius_m") for p in problems)
    assert any(p.startswith("train.speed_kmh") for p in problems)
    assert any("spans sum to 81 m" in p for p in problems)
    assert len(problems) == 3
    g = tmp_path / "t.toml"
    g.write_text('[scenario]\nname = "x"\n[bridge]\nlength_m = "long"\nspans_m = [36, 45]\n')
    with pytest.raises(ConfigurationError) as err:
        load_scenario(g)
    assert [p.split(":")[0] for p in err.value.problems] == ["bridge.length_m"]


def test_component_factors_reach_the_run_motion():
    """earthquake.component_scale = [1, 1, -1] gives the run the default motion with its up
    component's sign turned (exact); a list of two is refused naming the key."""
    from cosim.study.ground import run_ground_motion
    from cosim.study.setup import plan_run

    base = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    turned = base.with_overrides({"earthquake.component_scale": [1, 1, -1]})
    plain = run_ground_motion(plan_run(base, "coupled")).acceleration_enu
    flipped = run_ground_motion(plan_run(turned, "coupled")).acceleration_enu
    np.testing.assert_array_equal(flipped, plain * np.array([1.0, 1.0, -1.0]))
    with pytest.raises(ConfigurationError, match=r"earthquake\.component_scale: must be three"):
        base.with_overrides({"earthquake.component_scale": [1, 1]})


def test_values_the_models_cannot_take_are_refused_with_their_keys():
    """NaN anywhere, ±inf where a finite number is meant, a negative seed, conicity at
    either end of (0, 0.5), friction 0 and an empty name are refused at once, each with its
    key: they had run without ground motion (a NaN or distant start), or failed later
    with a traceback or a message naming no key. A straight deck keeps radius inf."""
    sc = load_scenario(REPO_ROOT / "examples" / "paper.toml")
    bad = {"earthquake.start_s": float("nan"), "earthquake.scale": float("inf"),
           "train.spacing_m": float("inf"), "track.approach_m": float("inf"),
           "train.speed_kmh": float("inf"), "earthquake.seed": -1, "track.conicity": 0.5,
           "train.friction": 0.0, "scenario.name": ""}
    with pytest.raises(ConfigurationError) as err:
        sc.with_overrides(bad)
    problems = err.value.problems
    assert len(problems) == len(bad)
    for key in bad:
        assert any(p.startswith(f"{key}:") for p in problems), key
    for key, value in (("earthquake.start_s", float("inf")), ("track.conicity", 0.0),
                       ("scenario.name", "a/b")):
        with pytest.raises(ConfigurationError, match=key.replace(".", r"\.")):
            sc.with_overrides({key: value})
    assert sc.with_overrides({"bridge.radius_m": float("inf")}).bridge.radius_m == float("inf")
    with pytest.raises(ConfigurationError, match=r"solver\.implicit: expected true or false, "
                                                 r"got str 'True'"):
        sc.with_overrides({"solver.implicit": "True"})


def test_a_scenario_path_that_is_no_toml_text_is_a_clear_error(tmp_path):
    """A folder or a file that is not UTF-8 is a ConfigurationError naming it (they had
    been tracebacks)."""
    with pytest.raises(ConfigurationError, match="is a folder"):
        load_scenario(tmp_path)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe[scenario]\n")
    with pytest.raises(ConfigurationError, match="not UTF-8"):
        load_scenario(binary)
