"""Where the shared reference data are found: ``$COSIM_SHARED`` when set (empty, or a
folder that is not there: none, so that "no shared data" can be tested without moving
anything), else ``../shared`` beside the repository."""

from __future__ import annotations

from cosim import paths


def test_the_variable_names_the_folder(monkeypatch, tmp_path):
    (tmp_path / "ground-motions").mkdir()
    monkeypatch.setenv("COSIM_SHARED", str(tmp_path))
    assert paths.shared_dir() == tmp_path
    assert paths.ground_motion_dir() == tmp_path / "ground-motions"


def test_a_missing_or_empty_variable_means_no_shared_data(monkeypatch, tmp_path):
    for value in (str(tmp_path / "absent"), ""):
        monkeypatch.setenv("COSIM_SHARED", value)
        assert paths.shared_dir() is None
        assert paths.ground_motion_dir() is None


def test_without_the_variable_the_folder_beside_the_repository(monkeypatch):
    monkeypatch.delenv("COSIM_SHARED", raising=False)
    beside = paths.REPO_ROOT.parent / "shared"
    assert paths.shared_dir() == (beside if beside.is_dir() else None)
