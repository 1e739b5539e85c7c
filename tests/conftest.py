"""Test configuration: layer markers by folder, and access to the shared data.

Tests in ``tests/unit``, ``tests/reference``, ``tests/integration`` and ``tests/faults`` are
marked ``unit``, ``reference``, ``integration`` and ``faults``. Long runs carry ``slow`` and
are left out of the default run (``pytest -m "not slow"``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.paths import ground_motion_dir

_LAYERS = ("unit", "reference", "integration", "faults")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    tests = Path(__file__).resolve().parent
    for item in items:
        path = Path(str(item.fspath)).resolve()
        if not path.is_relative_to(tests):
            continue
        layer = path.relative_to(tests).parts[0]  # the folder below tests/, not any above it
        if layer in _LAYERS:
            item.add_marker(getattr(pytest.mark, layer))


@pytest.fixture(scope="session")
def managua_dir() -> Path:
    """Folder of the shared Managua ESSO records; skips the test when it is not there."""
    path = ground_motion_dir()
    if path is None:
        pytest.skip("shared ground motions not available ($COSIM_SHARED/ground-motions, or "
                    "../shared/ground-motions beside the repository)")
    return path
