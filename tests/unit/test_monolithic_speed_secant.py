"""The contact Newton matrix ``I − D·G`` and the secant pairs that correct it, against dense
linear algebra on random blocks (two vehicles of 8 wheels, some off the bridge)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.monolithic.compliance import NewtonMatrix, RailCompliance
from cosim.monolithic.secant import KEEP, SecantPairs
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


def _kept_and_true(seed: int):
    """The kept factors of ``J₀ = I − D·G₀`` on the active components, and a true Jacobian
    ``J`` of the residual: ``I − D·G`` with G off G₀ by a tenth, D by a fifth."""
    rng, compliance, blocks, d, rows, cols = _problem(seed)
    newton = NewtonMatrix.factor(compliance, blocks, SLOTS, ACTIVE)
    g0 = compliance.matrix[np.ix_(cols, rows)]
    d_on = d[np.ix_(rows, cols)]
    g = g0 + rng.normal(0.0, 0.01, g0.shape)
    true = np.eye(len(rows)) - (d_on + rng.normal(0.0, 0.06, d_on.shape)) @ g
    return rng, newton, np.eye(len(rows)) - d_on @ g0, true, rows


def _walk(newton, true, rng, n_pairs, pairs):
    """``n_pairs`` pairs of a linear residual ``R(F) = J·F`` added as the contact solve adds
    them: the residual at each iterate solved (:meth:`SecantPairs.step`, every pair in),
    then the pair to the next iterate, ``follows`` from the second on. The pairs and the
    last residual."""
    f = rng.normal(size=len(pairs.rows))
    r = true @ f
    follows = False
    for _ in range(n_pairs):
        _, pairs = pairs.step(newton, r, follows)
        step = rng.normal(size=len(f))  # any direction: the pairs are of the map alone
        f, r_next = f - step, true @ (f - step)
        pairs, r, follows = pairs.added(-step, r_next - r), r_next, True
    return pairs, r


def test_the_step_is_the_dense_multi_secant_update():
    """With five pairs, the step is a dense solve of ``J₀ + (W − J₀·S)·(SᵀS)⁻¹·Sᵀ`` (1e-9
    relative: the update's conditioning), and not the kept matrix's."""
    rng, newton, j0, true, rows = _kept_and_true(2)
    pairs, _ = _walk(newton, true, rng, 5, SecantPairs.empty(rows, 5e-3))
    s, w = pairs.s.T, pairs.w.T
    updated = j0 + (w - j0 @ s) @ np.linalg.solve(s.T @ s, s.T)
    r = rng.normal(size=len(rows))
    got, _ = pairs.step(newton, r, False)
    want = np.linalg.solve(updated, r)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    assert np.abs(newton.solve(r) - want).max() > 1e-3 * np.abs(want).max()


@pytest.mark.parametrize("n_pairs", [1, 6, KEEP + 5])
def test_the_updated_jacobian_maps_each_pair_exactly(n_pairs):
    """``J⁻¹·w = s`` for every pair in (the secant equations, 1e-9 relative), the newest
    :data:`KEEP` and at most as many as rows: the oldest beyond them are dropped."""
    rng, newton, _, true, rows = _kept_and_true(3)
    pairs, _ = _walk(newton, true, rng, n_pairs, SecantPairs.empty(rows, 5e-3))
    assert len(pairs) == min(n_pairs, KEEP)
    for s, w in zip(pairs.s, pairs.w, strict=True):
        got, _ = pairs.step(newton, w, False)
        np.testing.assert_allclose(got, s, rtol=1e-9, atol=1e-9 * np.abs(s).max())
    np.testing.assert_allclose(pairs.w, pairs.s @ true.T, rtol=1e-12, atol=1e-12)


def test_a_pair_that_follows_is_solved_from_the_residuals_solves():
    """The ``J₀⁻¹·w`` of a pair that follows the last step, taken as the difference of the
    two residuals' solves, equals its own solve (1e-12 relative), and so does every pair's
    after new factors (all solved again with them); ``Sᵀ·B``, grown a row and a column a
    pair, equals its product formed anew."""
    rng, newton, _, true, rows = _kept_and_true(4)
    pairs, r = _walk(newton, true, rng, 7, SecantPairs.empty(rows, 5e-3))
    _, pairs = pairs.step(newton, r, True)
    own = newton.solve(pairs.w.T).T
    np.testing.assert_allclose(pairs.b, own, rtol=1e-12, atol=1e-12 * np.abs(own).max())
    np.testing.assert_allclose(pairs.sb, pairs.s @ pairs.b.T, rtol=1e-12,
                               atol=1e-12 * np.abs(pairs.sb).max())
    _, _, blocks, _, _, _ = _problem(4)
    other = NewtonMatrix.factor(_problem(5)[1], blocks, SLOTS, ACTIVE)
    _, again = pairs.step(other, r, False)
    assert again.newton is other
    np.testing.assert_allclose(again.b, other.solve(pairs.w.T).T, rtol=1e-12,
                               atol=1e-12 * np.abs(own).max())
    np.testing.assert_allclose(again.sb, again.s @ again.b.T, rtol=1e-12,
                               atol=1e-12 * np.abs(again.sb).max())


def test_pairs_are_values_and_only_the_newest_asked_for_enter():
    """Adding and stepping leave the pairs they start from as they were; with ``newest``
    zero the step is the kept matrix's, with ``newest = 2`` that of the two newest pairs
    alone; dependent pairs (one direction recorded three times) give the kept matrix's
    step instead of a singular solve."""
    rng, newton, _, true, rows = _kept_and_true(6)
    pairs, r = _walk(newton, true, rng, 6, SecantPairs.empty(rows, 5e-3))
    copies = [x.copy() for x in (pairs.s, pairs.w, pairs.b, pairs.sb)]
    stepped, _ = pairs.step(newton, r, True)
    pairs.added(r, r)
    for x, kept in zip((pairs.s, pairs.w, pairs.b, pairs.sb), copies, strict=True):
        np.testing.assert_array_equal(x, kept)
    np.testing.assert_array_equal(pairs.step(newton, r, True, 0)[0], newton.solve(r))
    two = SecantPairs(rows, 5e-3, pairs.s[-2:], pairs.w[-2:], pairs.b[:0], pairs.sb[:0, :0])
    np.testing.assert_allclose(pairs.step(newton, r, True, 2)[0],
                               two.step(newton, r, False)[0], rtol=1e-12)
    assert not np.allclose(stepped, two.step(newton, r, False)[0], rtol=1e-6)
    same = SecantPairs.empty(rows, 5e-3)
    for _ in range(3):
        same = same.added(pairs.s[0], pairs.w[0])
    np.testing.assert_array_equal(same.step(newton, r, False)[0], newton.solve(r))


def test_pairs_serve_their_rows_and_step_size_only():
    """``serve``: the same active components and step size."""
    rows = np.array([0, 1, 2, 6, 7, 8])
    pairs = SecantPairs.empty(rows, 5e-3)
    assert pairs.serve(rows.copy(), 5e-3)
    assert not pairs.serve(rows, 2.5e-3)
    assert not pairs.serve(rows[:-3], 5e-3)


def test_the_compiled_step_pivots_and_grows_as_numpy_does():
    """``corrected_step`` against NumPy: the grown ``B`` and ``Sᵀ·B`` and the step on the
    newest n pairs, for pairs whose ``Sᵀ·B`` needs row exchanges (a zero leading entry:
    1e-12 relative), for each n; n = 0 gives the plain step, uncorrected."""
    from cosim.monolithic.secant_kernel import corrected_step

    rng = np.random.default_rng(12)
    width, k, j = 9, 4, 2
    s = rng.normal(size=(k, width))
    b_all = rng.normal(size=(k, width))
    b_all[0] -= (s[0] @ b_all[0]) / (s[0] @ s[0]) * s[0]  # s₀·b₀ = 0: the first pivot
    x0 = rng.normal(size=width)
    sb_all = s @ b_all.T
    for n in range(1, k + 1):
        step, b, sb, corrected = corrected_step(x0, s, b_all[:j].copy(), sb_all[:j, :j].copy(),
                                                b_all[j:].copy(), n)
        assert corrected
        np.testing.assert_allclose(b, b_all, rtol=1e-12)
        np.testing.assert_allclose(sb, sb_all, rtol=1e-12, atol=1e-12)
        lo = k - n
        c = np.linalg.solve(sb_all[lo:, lo:], s[lo:] @ x0)
        np.testing.assert_allclose(step, x0 + c @ (s[lo:] - b_all[lo:]), rtol=1e-12)
    step, _, _, corrected = corrected_step(x0, s, b_all, sb_all, b_all[:0], 0)
    assert not corrected and np.array_equal(step, x0)
