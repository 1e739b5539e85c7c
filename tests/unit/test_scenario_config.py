"""Scenario files: the shipped examples load; bad files list every problem with its key."""

from __future__ import annotations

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
