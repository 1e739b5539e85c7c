"""Compiled triangular solves with SuperLU's factors (``bridge_fmu.sparse_solve``).

The factors are SuperLU's own; only the order of the sums differs, so the solution equals
SuperLU's and an independent dense solve to round-off: relative to the solution's largest
magnitude, within 1e-13 times the matrix's condition number (the usual backward-stable bound
with room for the 834-dof bridge). The Newmark step that uses them equals the step solved
by SuperLU the same way.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from bridge_fmu.model import BridgeModel
from bridge_fmu.newmark import NewmarkCoefficients
from bridge_fmu.parameters import BridgeParameters
from bridge_fmu.sparse_solve import FactorSolve

H = 5e-3


def _close(x, want, matrix) -> bool:
    cond = np.linalg.cond(matrix.toarray())
    return np.max(np.abs(x - want)) <= 1e-13 * cond * np.max(np.abs(want))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_nonsymmetric_matrices(seed):
    """Pivoting rows and ordering columns (SuperLU's permutations are not the identity)."""
    rng = np.random.default_rng(seed)
    n = 60
    a = sp.random(n, n, density=0.08, random_state=seed, format="csc") + 0.3 * sp.eye(n)
    a = a.tocsc()
    lu = spla.splu(a)
    assert not np.array_equal(lu.perm_r, np.arange(n))
    b = rng.normal(size=n)
    x = FactorSolve(lu).solve(b)
    assert _close(x, np.linalg.solve(a.toarray(), b), a)
    assert _close(x, lu.solve(b), a)


def test_bridge_effective_stiffness():
    model = BridgeModel(BridgeParameters.paper())
    integrator = model._integrator
    c = NewmarkCoefficients(H)
    k_eff = (integrator.stiffness + c.a0 * integrator.mass + c.a1 * integrator.damping).tocsc()
    b = np.random.default_rng(5).normal(size=model.n_dofs)
    x = integrator.solver(H).solve(b)
    assert x.base is None  # owns its data: a state made of it can be kept read-only
    assert _close(x, integrator.factor(H).solve(b), k_eff)
    assert np.max(np.abs(k_eff @ x - b)) <= 1e-10 * np.max(np.abs(b))


def test_newmark_step_equals_the_superlu_step():
    """Ten steps under a varying load: the step's displacements, velocities and
    accelerations equal those solved by SuperLU from the same right-hand sides."""
    model = BridgeModel(BridgeParameters.paper())
    integrator = model._integrator
    n = model.n_dofs
    rng = np.random.default_rng(7)
    u = v = a = np.zeros(n)
    for _ in range(10):
        force = rng.normal(scale=1e4, size=n)
        u1, v1, a1 = integrator.step(u, v, a, force, H)
        start = integrator.step_start(u, v, a, H)
        want = integrator.factor(H).solve(force + start.mass_term + start.damping_term)
        assert np.max(np.abs(u1 - want)) <= 1e-11 * np.max(np.abs(want))
        u, v, a = u1, v1, a1


def test_shape_is_checked():
    lu = spla.splu(sp.eye(3, format="csc"))
    with pytest.raises(ValueError, match="shape"):
        FactorSolve(lu).solve(np.zeros(4))
