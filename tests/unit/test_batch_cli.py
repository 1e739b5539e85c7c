"""`cosim batch` reports bad sweep files and missing runners as errors (exit status 2)."""

from __future__ import annotations

from cosim.cli import main
from cosim.paths import REPO_ROOT

PAPER = REPO_ROOT / "examples" / "paper.toml"


def test_a_bad_sweep_file_is_an_error_listing_its_problems(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[sweep]\nname = "x"\nbase = "paper.toml"\nmode = "all"\n'
                    '[parameters]\n"train.sped_kmh" = [1]\n')
    assert main(["batch", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "sweep.mode" in err and "parameters.train.sped_kmh" in err


def test_a_missing_base_scenario_is_an_error(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text('[sweep]\nname = "x"\nbase = "nowhere.toml"\n'
                    '[parameters]\n"train.speed_kmh" = [100]\n')
    assert main(["batch", str(path)]) == 2
    assert "nowhere.toml: no such file" in capsys.readouterr().err


def test_a_missing_runner_is_an_error_before_any_worker_starts(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text(f'[sweep]\nname = "x"\nbase = "{PAPER}"\n'
                    'runner = "cosim.nothing_here:run"\n'
                    '[parameters]\n"train.speed_kmh" = [100]\n')
    assert main(["batch", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "case runner 'cosim.nothing_here:run' is not available" in capsys.readouterr().err
