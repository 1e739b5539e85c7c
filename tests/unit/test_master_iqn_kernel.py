"""The compiled steps of an IQN-ILS update (:mod:`cosim.master.iqn_kernel`) against NumPy.

The factorisation kept by ``least_squares_iterate`` (module docstring's layout: ``Qt`` rows
the columns of Q, ``R`` upper triangular) must stay a QR factorisation of the model's
columns through insertions in front and cuts at the end: Q orthonormal and Q·R the
columns to a few 1e-16 (bounds 1e-13: columns of length 300 with a third of the rows
idle, condition numbers of order ten), R exactly zero below its diagonal, and |R_ii|
those of NumPy's Householder QR (unique up to signs). The iterate is the least-squares
one (``numpy.linalg.lstsq``), and every outcome that asks for a factorisation from scratch
is reached where it should be.
"""

from __future__ import annotations

import numpy as np

from cosim.master.iqn_kernel import (
    DEPENDENT,
    FILTERED,
    SOLVED,
    SUPPORT,
    column_pair,
    least_squares_iterate,
)

N = 300
EPS = 1e-8


def _columns(rng, count: int) -> np.ndarray:
    """``count`` columns (one per row) of length N, zero on a third of the rows."""
    out = rng.standard_normal((count, N))
    out[:, ::3] = 0.0
    return out


def _store(V: np.ndarray, W: np.ndarray) -> tuple:
    norms = np.sqrt((V * V).sum(axis=1))
    nonzeros = np.count_nonzero(V, axis=1).astype(np.int64)
    return V, W, norms, nonzeros


def _check_factorisation(Qt, R, model) -> None:
    """``model`` (n, k): columns newest first."""
    k = model.shape[1]
    Q = Qt[:k].T
    assert np.max(np.abs(Q.T @ Q - np.eye(k))) < 1e-13
    assert np.max(np.abs(Q @ R[:k, :k] - model)) < 1e-13 * np.max(np.abs(model))
    assert not np.tril(R[:k, :k], -1).any()
    np.testing.assert_allclose(np.abs(np.diag(R[:k, :k])),
                               np.abs(np.diag(np.linalg.qr(model)[1])), rtol=1e-12)


def test_insertions_in_front_and_cuts_at_the_end_keep_a_qr_factorisation():
    """Twelve columns inserted one by one in front, with the two oldest cut off after the
    fifth and the eighth insertion (as old macro steps leave the model): after each, the
    kept factorisation is one of the model's columns, and the iterate is the least-squares
    one of ``lstsq`` (1e-12 relative of the correction)."""
    rng = np.random.default_rng(1)
    V, W = _columns(rng, 12), rng.standard_normal((12, N))
    V, W, norms, nonzeros = _store(V, W)
    Qt, R = np.zeros((13, N)), np.zeros((13, 13))
    lo, keep = 0, 0
    for hi in range(1, 13):
        if hi in (6, 9):
            lo += 2
            keep -= 2
        r, x_tilde = rng.standard_normal(N), rng.standard_normal(N)
        status, iterate = least_squares_iterate(Qt, R, keep, True, V, W, norms, nonzeros,
                                                lo, hi, r, x_tilde, EPS)
        assert status == SOLVED
        keep = hi - lo
        model = V[lo:hi][::-1].T
        _check_factorisation(Qt, R, model)
        c = np.linalg.lstsq(model, -r, rcond=None)[0]
        correction = W[lo:hi][::-1].T @ c
        np.testing.assert_allclose(iterate - x_tilde, correction, rtol=0,
                                   atol=1e-12 * np.max(np.abs(correction)))


def test_a_cut_without_insertion_solves_with_the_remaining_columns():
    """No new column (the first update of a macro step), the oldest column cut: the
    iterate of the newest ``keep`` columns."""
    rng = np.random.default_rng(2)
    V, W, norms, nonzeros = _store(_columns(rng, 5), rng.standard_normal((5, N)))
    Qt, R = np.zeros((6, N)), np.zeros((6, 6))
    for hi in range(1, 6):
        least_squares_iterate(Qt, R, hi - 1, True, V, W, norms, nonzeros, 0, hi,
                              np.zeros(N), np.zeros(N), EPS)
    r, x_tilde = rng.standard_normal(N), rng.standard_normal(N)
    status, iterate = least_squares_iterate(Qt, R, 4, False, V, W, norms, nonzeros, 1, 5, r,
                                            x_tilde, EPS)
    assert status == SOLVED
    model = V[1:5][::-1].T
    c = np.linalg.lstsq(model, -r, rcond=None)[0]
    np.testing.assert_allclose(iterate, x_tilde + W[1:5][::-1].T @ c, rtol=0, atol=1e-12)


def test_outcomes_that_ask_for_a_factorisation_from_scratch():
    """A column in the span of the kept ones (exactly: DEPENDENT; to 1e-10 of its norm:
    the filter's FILTERED) and more columns than the support of any one (SUPPORT)."""
    rng = np.random.default_rng(3)
    base = _columns(rng, 2)
    exact = np.vstack([base, base[0] + base[1]])
    near = np.vstack([base, base[0] + base[1] + 1e-10 * _columns(rng, 1)[0]])
    for columns, expected in ((exact, DEPENDENT), (near, FILTERED)):
        V, W, norms, nonzeros = _store(columns, rng.standard_normal((3, N)))
        Qt, R = np.zeros((4, N)), np.zeros((4, 4))
        for hi in (1, 2):
            assert least_squares_iterate(Qt, R, hi - 1, True, V, W, norms, nonzeros, 0, hi,
                                         np.ones(N), np.zeros(N), EPS)[0] == SOLVED
        status, _ = least_squares_iterate(Qt, R, 2, True, V, W, norms, nonzeros, 0, 3,
                                          np.ones(N), np.zeros(N), EPS)
        assert status == expected
    sparse = np.zeros((3, N))
    sparse[:, :2] = rng.standard_normal((3, 2))  # support 2, three columns
    V, W, norms, nonzeros = _store(sparse, rng.standard_normal((3, N)))
    status, _ = least_squares_iterate(np.zeros((4, N)), np.zeros((4, 4)), 0, True, V, W, norms,
                                      nonzeros, 0, 3, np.ones(N), np.zeros(N), EPS)
    assert status == SUPPORT


def test_column_pair_is_the_numpy_formulas():
    """The scaled residual and the pair's entries are the same IEEE operations as the NumPy
    expressions (bitwise); the squared norm agrees to round-off and the non-zero count
    exactly; the copy of H(x) is taken."""
    rng = np.random.default_rng(4)
    x, x_tilde, scale = rng.standard_normal(N), rng.standard_normal(N), 0.5 + rng.random(N)
    r_last, x_tilde_last = rng.standard_normal(N), rng.standard_normal(N)
    x_tilde[::4] = x[::4]
    r_last[::4] = 0.0  # zero entries of the new column
    kept_last = x_tilde_last.copy()
    r, v, w = np.empty(N), np.empty(N), np.empty(N)
    squared, nonzeros = column_pair(x, x_tilde, scale, r, r_last, x_tilde_last, v, w, True)
    assert np.array_equal(r, (x_tilde - x) / scale)
    assert np.array_equal(v, r - r_last)
    assert np.array_equal(w, x_tilde - kept_last)
    assert np.array_equal(x_tilde_last, x_tilde)
    assert nonzeros == np.count_nonzero(v) < N
    np.testing.assert_allclose(squared, v @ v, rtol=1e-14)
    assert column_pair(x, x_tilde, scale, r, r_last, x_tilde_last, v, w, False) == (0.0, 0)


def test_a_nearly_dependent_column_keeps_q_orthonormal():
    """A new column 1e-7 of its norm away from the span of the kept ones (it passes the
    filter's 1e-8): one Gram–Schmidt pass would leave Q orthogonal only to about 1e-9
    (round-off over the 1e-7 left); reorthogonalised once, to round-off."""
    rng = np.random.default_rng(5)
    base = _columns(rng, 3)
    near = base[0] - 2.0 * base[1] + 0.5 * base[2]
    near = near + 1e-7 * np.linalg.norm(near) * _columns(rng, 1)[0] / np.sqrt(N)
    V, W, norms, nonzeros = _store(np.vstack([base, near]), rng.standard_normal((4, N)))
    Qt, R = np.zeros((5, N)), np.zeros((5, 5))
    for hi in range(1, 5):
        status, _ = least_squares_iterate(Qt, R, hi - 1, True, V, W, norms, nonzeros, 0, hi,
                                          np.ones(N), np.zeros(N), EPS)
        assert status == SOLVED
    Q = Qt[:4].T
    assert np.max(np.abs(Q.T @ Q - np.eye(4))) < 1e-13
    model = V[::-1].T
    assert np.max(np.abs(Q @ R[:4, :4] - model)) < 1e-13 * np.max(np.abs(model))
