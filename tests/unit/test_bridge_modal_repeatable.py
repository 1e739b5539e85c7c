"""The paper bridge's modes come out the same at every call and in every process (ARPACK
started from a fixed vector, ``bridge_fmu.modal.START_SEED``); before, its random start
flipped or mixed mode shapes between calls (differences of 1.4e-3 in the shapes)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from bridge_fmu import modal
from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters

_PROBE = """
import numpy as np
from bridge_fmu import modal
from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
m = BridgeModel(BridgeParameters.paper())
omega, shapes = modal.eigen_solve(m.stiffness, m.mass, 20)
print(repr(float(np.abs(shapes).sum())), repr(float(shapes[:, 7] @ np.arange(len(shapes)))))
"""


@pytest.fixture(scope="module")
def model() -> BridgeModel:
    return BridgeModel(BridgeParameters.paper())


def test_modes_repeat_bit_for_bit_within_a_process(model):
    assert model.stiffness.shape[0] > modal._DENSE_LIMIT  # the ARPACK path
    first = modal.eigen_solve(model.stiffness, model.mass, 20)
    again = modal.eigen_solve(model.stiffness, model.mass, 20)
    below = modal.eigen_solve(model.stiffness, model.mass, None, 10.0)
    below_again = modal.eigen_solve(model.stiffness, model.mass, None, 10.0)
    for a, b in ((first, again), (below, below_again)):
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_modes_repeat_bit_for_bit_in_another_process(model):
    _, shapes = modal.eigen_solve(model.stiffness, model.mass, 20)
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         check=True, timeout=120)
    there = [float(x) for x in out.stdout.split()]
    assert there == [float(np.abs(shapes).sum()), float(shapes[:, 7] @ np.arange(len(shapes)))]
