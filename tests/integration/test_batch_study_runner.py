"""A sweep of real co-simulations (FMUs through FMPy) against the same cases run one by one.

Uses the project's case runner (``cosim.study.run:run_scenario_file``) and metrics reader
(``cosim.results:summary_metrics``) on the quick scenario; skipped while either is missing.
The runs are deterministic, so the metrics of a case run on a worker must equal those of the
case's scenario file run alone in this process, to the last bit.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cosim.batch import load_sweep, read_summary, run_sweep
from cosim.batch.record import COMPLETED, flatten_metrics
from cosim.batch.references import resolve
from cosim.batch.store import SweepStore
from cosim.batch.sweep import DEFAULT_METRICS, DEFAULT_RUNNER
from cosim.paths import REPO_ROOT

QUICK = REPO_ROOT / "examples" / "quick.toml"

pytestmark = pytest.mark.slow


def test_four_real_cases_on_two_workers_equal_the_cases_run_one_by_one(tmp_path: Path):
    # a broken install (the runner not importable) or a missing example fails, not skips
    runner, summary_metrics = resolve(DEFAULT_RUNNER), resolve(DEFAULT_METRICS)
    assert QUICK.is_file(), QUICK
    sweep_path = tmp_path / "sweep.toml"
    sweep_path.write_text(
        f'[sweep]\nname = "real"\nbase = "{QUICK}"\n'
        '[parameters]\n"earthquake.start_s" = [0.0, 0.54]\n"train.speed_kmh" = [100, 120]\n',
        encoding="utf-8",
    )
    sweep = load_sweep(sweep_path)
    outcome = run_sweep(sweep, tmp_path / "out", workers=2)
    assert [r.status for r in outcome.records] == [COMPLETED] * 4, [
        r.error for r in outcome.records]
    table = read_summary(outcome.summary_hdf5)
    store = SweepStore(tmp_path / "out")
    for case in sweep.cases:
        alone = tmp_path / f"alone-{case.case_id}.h5"
        runner(store.scenario_path(case.case_id), alone)
        expected = flatten_metrics(summary_metrics(alone))
        row = table.row(case.case_id)
        numeric = {k: v for k, v in expected.items()
                   if isinstance(v, float) and "wall" not in k and math.isfinite(v)}
        assert numeric, "no numeric metrics to compare"
        for name, value in numeric.items():
            assert row[name] == value, name
