"""The runs of ``cosim study``: one file per run, never two runs in one file, and the
command's arguments checked before anything runs."""

from __future__ import annotations

import pytest

from cosim.cli import main
from cosim.errors import ConfigurationError
from cosim.paths import REPO_ROOT
from cosim.scenario import load_scenario
from cosim.study import study
from cosim.study.study import run_study, start_label, study_runs

QUICK = REPO_ROOT / "examples" / "quick.toml"


@pytest.fixture(scope="module")
def quick():
    return load_scenario(QUICK)


@pytest.fixture
def no_runs(monkeypatch):
    """Any run the study starts is recorded instead of simulated (and the report skipped)."""
    started = []
    monkeypatch.setattr(study, "_run_one", lambda *args: started.append(args))
    monkeypatch.setattr("cosim.results.report.write_report", lambda *args: None)
    return started


def test_the_paper_starts_keep_their_two_decimal_names(quick):
    names = [run.file_name for run in study_runs(quick)]
    assert names == ["quick_train-only.h5", "quick_ec8-mass.h5", "quick_coupled.h5",
                     "quick_coupled_eq0.54s.h5", "quick_coupled_eq3.11s.h5",
                     "quick_coupled_eq5.67s.h5"]


def test_starts_equal_to_two_decimals_get_distinct_files(quick):
    """0.541 and 0.544 (both 0.54 to two decimals), 0.004 and -0.001 (0.00 and -0.00):
    each start has its own file, named by the start in full."""
    runs = study_runs(quick, (0.541, 0.544, 0.004, -0.001, 3.0))
    names = [run.file_name for run in runs[3:]]
    assert names == ["quick_coupled_eq0.541s.h5", "quick_coupled_eq0.544s.h5",
                     "quick_coupled_eq0.004s.h5", "quick_coupled_eq-0.001s.h5",
                     "quick_coupled_eq3.00s.h5"]
    assert [run.overrides for run in runs[3:]] == [
        (("earthquake.start_s", s),) for s in (0.541, 0.544, 0.004, -0.001, 3.0)]
    assert (start_label(0.54), start_label(1e-5), start_label(-1.5)) == ("0.54", "1e-05",
                                                                         "-1.50")


def test_a_timing_start_equal_to_the_scenario_s_own_is_its_coupled_run(quick):
    """``--starts 0`` on a scenario starting its earthquake at 0: no second run of the same
    case (it had run twice, as quick_coupled.h5 and quick_coupled_eq0.00s.h5); legend labels
    of starts that round alike differ, as their file names do."""
    from cosim.results.labels import earthquake_label

    assert quick.earthquake.start_s == 0.0
    names = [run.file_name for run in study_runs(quick, (0.0, 0.54))]
    assert names == ["quick_train-only.h5", "quick_ec8-mass.h5", "quick_coupled.h5",
                     "quick_coupled_eq0.54s.h5"]
    assert (earthquake_label(0.54), earthquake_label(0.541)) == (
        "earthquake at τ = 0.54 s", "earthquake at τ = 0.541 s")


@pytest.mark.parametrize("starts", [(3.11, 3.11), (0.0, -0.0), (0.54, 1.0, 0.54)])
def test_the_same_start_twice_is_refused(quick, starts):
    with pytest.raises(ConfigurationError, match="given twice"):
        study_runs(quick, starts)


def test_a_duplicate_start_stops_the_study_before_any_run(quick, tmp_path, no_runs):
    with pytest.raises(ConfigurationError, match=r"--starts.*3\.11 s is given twice"):
        run_study(quick, tmp_path / "out", starts_s=(3.11, 3.11))
    assert no_runs == [] and not (tmp_path / "out").exists()


def test_the_command_refuses_duplicate_starts_and_workers_below_one(tmp_path, capsys,
                                                                    no_runs):
    """Both are refused with exit status 2 and a message naming the input; nothing runs."""
    out = tmp_path / "out"
    assert main(["study", str(QUICK), "--out", str(out), "--starts", "3.11", "3.11"]) == 2
    assert "3.11 s is given twice" in capsys.readouterr().err
    for workers in ("0", "-3", "two"):
        with pytest.raises(SystemExit) as stop:
            main(["study", str(QUICK), "--out", str(out), "--workers", workers])
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert "--workers" in err and "must be a positive integer" in err
    assert no_runs == [] and not out.exists()
