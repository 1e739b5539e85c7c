"""A run defers Python's full garbage collections (``cosim.collection``) and gives
the thresholds back as they were, also when it fails, when runs overlap in threads and
when they nest."""

from __future__ import annotations

import gc
import threading

import pytest

from cosim.collection import FULL_COLLECTIONS_DEFERRED, young_collections_only


@pytest.fixture
def thresholds():
    before = gc.get_threshold()
    gc.set_threshold(700, 10, 10)
    yield
    gc.set_threshold(*before)


def test_full_collections_wait_while_inside_and_the_thresholds_come_back(thresholds):
    with young_collections_only():
        assert gc.get_threshold() == (700, 10, FULL_COLLECTIONS_DEFERRED)
        with young_collections_only():
            assert gc.get_threshold()[2] == FULL_COLLECTIONS_DEFERRED
        assert gc.get_threshold()[2] == FULL_COLLECTIONS_DEFERRED  # the outer run goes on
    assert gc.get_threshold() == (700, 10, 10)
    with pytest.raises(RuntimeError), young_collections_only():
        raise RuntimeError("a run failing")
    assert gc.get_threshold() == (700, 10, 10)


def test_runs_overlapping_in_threads_restore_the_thresholds_once_all_have_ended(thresholds):
    """Run A starts, run B starts, A ends (B still running: no full collections), B ends."""
    a_in, b_in, a_out, b_out = (threading.Event() for _ in range(4))
    seen = {}

    def run_a():
        with young_collections_only():
            a_in.set()
            b_in.wait(5)
        a_out.set()

    def run_b():
        a_in.wait(5)
        with young_collections_only():
            b_in.set()
            a_out.wait(5)
            seen["after A"] = gc.get_threshold()
        b_out.set()

    threads = [threading.Thread(target=f) for f in (run_a, run_b)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert b_out.is_set()
    assert seen["after A"][2] == FULL_COLLECTIONS_DEFERRED
    assert gc.get_threshold() == (700, 10, 10)


def test_a_run_defers_full_collections(thresholds, monkeypatch, tmp_path):
    """``run_plan`` runs its solver inside :func:`young_collections_only`."""
    from pathlib import Path

    from cosim.scenario.config import load_scenario
    from cosim.study import monolithic_backend
    from cosim.study.run import run_plan
    from cosim.study.setup import plan_run

    seen = []

    def solver(*args, **kwargs):
        seen.append(gc.get_threshold())
        raise RuntimeError("stopped here")

    monkeypatch.setattr(monolithic_backend, "run_monolithic", solver)
    paper = Path(__file__).resolve().parents[2] / "examples" / "paper.toml"
    plan = plan_run(load_scenario(paper).with_overrides({"train.vehicles": 1,
                                                         "solver.duration_s": 0.01}))
    with pytest.raises(RuntimeError, match="stopped here"):
        run_plan(plan, tmp_path / "run.h5", solver="monolithic", base_dir=paper.parent)
    assert seen == [(700, 10, FULL_COLLECTIONS_DEFERRED)]
    assert gc.get_threshold() == (700, 10, 10)
