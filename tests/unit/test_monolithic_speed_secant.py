"""The contact Newton matrix ``I − D·G`` and its secant correction against dense linear
algebra on random blocks (two vehicles of 8 wheels, some off the bridge)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.monolithic.compliance import NewtonMatrix, RailCompliance, SecantCorrection
from cosim.monolithic.sensitivity import RAIL_COMPONENTS as R
from cosim.monolithic.sensitivity import VehicleSensitivity

SLOTS = (slice(0, 8), slice(8, 16))
ACTIVE = np.array([True] * 6 + [False] * 2 + [True] * 3 + [False] * 5)


def _problem(seed: int):
    """Random kept compliance G₀ (zero off the active points), block-diagonal D, the
    active rows/cols and the matching dense D."""
    rng = np.random.default_rng(seed)
    n = len(ACTIVE)
    g0 = rng.normal(0.0, 0.1, (R * n, 3 * n))
    g0.reshape(n, R, 3 * n)[~ACTIVE] = 0.0
    g0.reshape(R * n, n, 3)[:, ~ACTIVE] = 0.0
    blocks = [VehicleSensitivity(rng.normal(0.0, 0.3, (24, 8 * R)), ACTIVE[sl], 5e-3)
              for sl in SLOTS]
    d = np.zeros((3 * n, R * n))
    for sl, b in zip(SLOTS, blocks, strict=True):
        d[3 * sl.start:3 * sl.stop, R * sl.start:R * sl.stop] = b.matrix
    rows = np.flatnonzero(np.repeat(ACTIVE, 3))
    cols = np.flatnonzero(np.repeat(ACTIVE, R))
    compliance = RailCompliance(g0, ACTIVE.copy(), 5e-3)
    return rng, compliance, blocks, d, rows, cols


def _apply_d(d, rows, cols):
    return lambda rail: d[np.ix_(rows, cols)] @ rail


def test_newton_matrix_solves_the_dense_system():
    """The factored matrix on the active wheels solves ``(I − D·G₀) x = r`` as a dense
    solve of the same matrix does (1e-10 relative: a well-conditioned 27 × 27 system)."""
    rng, compliance, blocks, d, rows, _ = _problem(1)
    newton = NewtonMatrix.factor(compliance, blocks, SLOTS, ACTIVE)
    dense = (np.eye(3 * len(ACTIVE)) - d @ compliance.matrix)[np.ix_(rows, rows)]
    r = rng.normal(size=len(rows))
    np.testing.assert_allclose(newton.solve(r), np.linalg.solve(dense, r), rtol=1e-10)
    assert newton.serves(ACTIVE, 5e-3, blocks)
    assert not newton.serves(ACTIVE, 2.5e-3, blocks)
    assert not newton.serves(ACTIVE, 5e-3, [blocks[0], None])


def test_secant_correction_equals_the_dense_corrected_matrix():
    """With three recorded differences, the Woodbury form equals a dense solve of
    ``I − D·(G₀ + (Y − G₀·S)·S⁺)`` (1e-9 relative, the conditioning of the update)."""
    rng, compliance, blocks, d, rows, cols = _problem(2)
    newton = NewtonMatrix.factor(compliance, blocks, SLOTS, ACTIVE)
    g0 = compliance.matrix[np.ix_(cols, rows)]
    g = g0 + rng.normal(0.0, 0.02, g0.shape)
    secant = SecantCorrection(compliance, rows, cols)
    s = rng.normal(size=(len(rows), 3))
    for column in s.T:
        secant.add(column, g @ column)
    r = rng.normal(size=len(rows))
    corrected = g0 + (g @ s - g0 @ s) @ np.linalg.pinv(s)
    dense = np.eye(len(rows)) - d[np.ix_(rows, cols)] @ corrected
    got = secant.solve(newton, _apply_d(d, rows, cols), r)
    np.testing.assert_allclose(got, np.linalg.solve(dense, r), rtol=1e-9)


@pytest.mark.parametrize("rank", [1, 4])
def test_secant_correction_is_exact_on_its_span(rank):
    """If the true compliance differs from G₀ only on the recorded directions
    (``G = G₀ + E·P_S``), the corrected solve is the Newton solve with the true G: the
    recorded differences are exact for a linear bridge (1e-9 relative)."""
    rng, compliance, blocks, d, rows, cols = _problem(3 + rank)
    newton = NewtonMatrix.factor(compliance, blocks, SLOTS, ACTIVE)
    g0 = compliance.matrix[np.ix_(cols, rows)]
    s = rng.normal(size=(len(rows), rank))
    g = g0 + rng.normal(0.0, 0.05, g0.shape) @ (s @ np.linalg.pinv(s))
    secant = SecantCorrection(compliance, rows, cols)
    for column in s.T:
        secant.add(column, g @ column)
    r = rng.normal(size=len(rows))
    true = np.eye(len(rows)) - d[np.ix_(rows, cols)] @ g
    np.testing.assert_allclose(secant.solve(newton, _apply_d(d, rows, cols), r),
                               np.linalg.solve(true, r), rtol=1e-9)
    # without the differences it is the kept matrix's solve, which differs
    plain = newton.solve(r)
    assert np.abs(plain - np.linalg.solve(true, r)).max() > 1e-6 * np.abs(plain).max()


def test_secant_correction_drops_dependent_and_old_differences():
    """Twelve recorded differences spanning only two directions (each recorded six times,
    scaled): the dependent ones are dropped (no singular solve) and the result is still the
    exact Newton solve when G differs from G₀ only on those directions (1e-8 relative)."""
    rng, compliance, blocks, d, rows, cols = _problem(9)
    newton = NewtonMatrix.factor(compliance, blocks, SLOTS, ACTIVE)
    g0 = compliance.matrix[np.ix_(cols, rows)]
    s = rng.normal(size=(len(rows), 2))
    g = g0 + rng.normal(0.0, 0.05, g0.shape) @ (s @ np.linalg.pinv(s))
    secant = SecantCorrection(compliance, rows, cols)
    for k in range(12):
        column = s[:, k % 2] * (1.0 + k)
        secant.add(column, g @ column)
    r = rng.normal(size=len(rows))
    true = np.eye(len(rows)) - d[np.ix_(rows, cols)] @ g
    np.testing.assert_allclose(secant.solve(newton, _apply_d(d, rows, cols), r),
                               np.linalg.solve(true, r), rtol=1e-8)


def test_a_compliance_block_is_the_gather_kept_per_index_pair():
    """``RailCompliance.block`` equals ``matrix[np.ix_(cols, rows)]``, is read-only, and is
    the same array for the same indices (a kept compliance's steps share it); other
    indices get their own, and the cache holds at most BLOCKS_KEPT pairs."""
    from cosim.monolithic.compliance import BLOCKS_KEPT

    _, compliance, _, _, rows, cols = _problem(5)
    block = compliance.block(cols, rows)
    assert np.array_equal(block, compliance.matrix[np.ix_(cols, rows)])
    assert not block.flags.writeable
    assert compliance.block(cols.copy(), rows.copy()) is block
    fewer = compliance.block(cols[:-6], rows[:-3])
    assert np.array_equal(fewer, compliance.matrix[np.ix_(cols[:-6], rows[:-3])])
    for k in range(BLOCKS_KEPT + 1):
        compliance.block(cols[k:], rows)
    assert len(compliance._blocks) <= BLOCKS_KEPT
