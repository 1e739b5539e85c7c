"""``cosim study`` on a cut-down quick scenario: the three cases and the timing study run
through the FMUs, each with the physics its case prescribes, and the figures and the report
are written."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.cli import main
from cosim.paths import REPO_ROOT
from cosim.results import RunFile

QUICK = REPO_ROOT / "examples" / "quick.toml"


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick_study")
    assert main(["study", str(QUICK), "--out", str(out), "--no-progress",
                 "--set", "solver.duration_s=0.2", "--set", "solver.step_s=0.02",
                 "--starts", "0.05", "0.1"]) == 0
    return out


def test_study_writes_every_run_figure_and_the_report(study_dir):
    """Cases i–iii plus one run per timing start, the four figures and report.html."""
    names = sorted(p.name for p in (study_dir / "runs").glob("*.h5"))
    assert names == sorted(["quick_train-only.h5", "quick_ec8-mass.h5", "quick_coupled.h5",
                            "quick_coupled_eq0.05s.h5", "quick_coupled_eq0.10s.h5"])
    for fig in ("fig3_ground_motion", "fig4_bridge_cases", "fig5_timing_study",
                "fig6_vehicles"):
        assert (study_dir / f"{fig}.png").stat().st_size > 10_000, fig
    assert "quick" in (study_dir / "report.html").read_text(encoding="utf-8")


def test_each_case_has_its_vehicles_and_earthquake(study_dir):
    """(i) train, zero ground motion; (ii) no vehicles, the earthquake; (iii) both. The
    earthquake of each timing run is zero before its start (relative to the first vehicle
    entering, τ = 0) and the same record after it, shifted by the start time."""
    runs = study_dir / "runs"
    with RunFile(runs / "quick_train-only.h5") as i:
        assert i.has("vehicle_01/P") and not i.attr("record_synthetic")
        assert np.all(i.signal("ground/a_east") == 0.0)
    with RunFile(runs / "quick_ec8-mass.h5") as ii:
        assert not ii.has("vehicle_01/P")
        assert np.abs(ii.signal("ground/a_east")).max() > 0.0
    with RunFile(runs / "quick_coupled.h5") as iii, \
            RunFile(runs / "quick_coupled_eq0.10s.h5") as late:
        t = iii.time
        a0, a1 = iii.signal("ground/a_north"), late.signal("ground/a_north")
        assert np.all(a1[t <= 0.1 + 1e-9] == 0.0)
        shift = round(0.1 / iii.step_s)
        np.testing.assert_allclose(a1[shift:], a0[:-shift], rtol=0, atol=1e-12)
        assert late.earthquake_start_s == pytest.approx(0.1)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_failing_case_does_not_stop_the_others(tmp_path, capsys, workers):
    """With record files that do not exist, the earthquake cases fail with the record error
    while case (i) completes; the report covers it and the exit status is 1. With worker
    processes the error comes back from them as it is (it used to break the process pool,
    failing case (i) too)."""
    status = main(["study", str(QUICK), "--out", str(tmp_path), "--no-progress",
                   "--workers", workers,
                   "--set", "solver.duration_s=0.05", "--set", "solver.step_s=0.05",
                   "--set", "earthquake.record=files", "--starts", "0.5",
                   "--set", 'earthquake.files=["no1.AT2", "no2.AT2", "no3.AT2"]'])
    out = capsys.readouterr().out
    assert status == 1
    assert out.count("FAILED") == 3 and out.count("RecordError: no1.AT2") == 3
    with RunFile(tmp_path / "runs" / "quick_train-only.h5") as run:
        assert run.status == "completed"
    assert (tmp_path / "report.html").exists()
