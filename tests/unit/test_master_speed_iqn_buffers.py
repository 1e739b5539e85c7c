"""IQN-ILS updates formed in preallocated buffers and compiled calls.

``IQNILS.update`` forms the scaled residual, the column pair ``(Δr, ΔH(x))`` and its copy of
``H(x)`` in buffers allocated once per :meth:`~cosim.master.iqn.IQNILS.initialize` (the pair
written straight into the column store) and the next iterate in a compiled call
(:mod:`cosim.master.iqn_kernel`). Reused buffers add aliasing hazards temporaries do not
have: an iterate handed back must not change in later updates, and a caller changing its
``x`` or ``H(x)`` arrays after the call must not change the model. Both are checked bitwise.
The iterates are checked against the earlier formulation (NumPy temporaries, SciPy's
``qr_insert`` and LAPACK's triangular solve: ``PreviousIQNILS`` below) to round-off, and the
least-squares iterate itself against a from-scratch ``numpy.linalg.lstsq`` solution.

The input sequence mimics the paper case: 993 coupled inputs, a third of them idle (zero in
every column), 2–3 columns per macro step, reuse of old steps, a nearly dependent column
(the QR filter drops it) and a retried macro step (started again without being ended).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, qr, qr_insert
from scipy.linalg.lapack import dtrtrs

from cosim.master.iqn import IQNILS, REFACTOR_EVERY, filtered_least_squares

N = 993


class PreviousIQNILS(IQNILS):
    """``IQNILS`` with the earlier update, copied: NumPy temporaries for ``r``, ``Δr``,
    ``ΔH(x)`` and the copy of ``H(x)``, the economic QR (Q (n, k), R) updated by SciPy's
    ``qr_insert`` and the coefficients by LAPACK's ``dtrtrs``; its factorisation is kept in
    ``_qr`` as ``(Q, R, lo, hi)``, which the base class only ever resets to ``None``."""

    def update(self, x, x_tilde):
        store = self._store
        r = (x_tilde - x) / self.scale
        if self._r is not None:
            store.append(r - self._r, x_tilde - self._xt)
        self._r, self._xt = r, x_tilde.copy()
        lo = max(store.first, store.stop - self.max_columns)
        c = self._coefficients(r, lo, store.stop) if lo < store.stop else None
        if c is None:
            return x + self.omega_init * (x_tilde - x)
        return x_tilde + c[::-1] @ store.W[store.rows(lo, store.stop)]

    def _coefficients(self, r, lo, hi):
        store = self._store
        rows = store.rows(lo, hi)
        kept = self._qr_updated(lo, hi)
        if kept is not None:
            Q, R = kept
            bad = np.abs(R.diagonal()) < self.filter_eps * np.maximum(store.norms[rows][::-1],
                                                                      1e-300)
            if not bad.any():
                c, info = dtrtrs(R, -(r @ Q))
                if info == 0:
                    self._qr = (Q, R, lo, hi)
                    self._qr_updates += 1
                    return c
        V = store.V[rows][::-1].T
        c_kept, kept = filtered_least_squares(V, r, self.filter_eps)
        self._qr = None
        if len(kept) == hi - lo:
            self._qr = (*qr(V, mode="economic", check_finite=False), lo, hi)
            self._qr_updates = 0
        if not len(kept):
            return None
        c = np.zeros(hi - lo)
        c[kept] = c_kept
        return c

    def _qr_updated(self, lo, hi):
        if self._qr is None or self._qr_updates >= REFACTOR_EVERY:
            return None
        Q, R, lo_qr, hi_qr = self._qr
        store = self._store
        if not (lo_qr <= lo < hi_qr and hi_qr <= hi <= hi_qr + 1):
            return None
        if hi - lo > store.nonzeros[store.rows(lo, hi)].max():
            return None
        k = hi_qr - lo
        Q, R = Q[:, :k], R[:k, :k]
        if hi == hi_qr + 1:
            try:
                Q, R = qr_insert(Q, R, store.V[hi - 1 - store.base], 0, which="col",
                                 check_finite=False)
            except LinAlgError:
                return None
        return Q, R


def coupling_sequence(seed: int, steps: int = 14, retried: int = 6, dependent: int = 9):
    """Events ``("start",)``, ``("update", x, x_tilde)``, ``("end", k)`` of a run.

    Step ``retried`` is iterated twice, then started again without ``end``; at the fourth
    update of step ``dependent`` the new residual difference is the sum of the two before
    plus 1e-12 noise (the filter's ``|R_ii| < 1e-8·norm`` drops one of the three).
    """
    rng = np.random.default_rng(seed)
    active = np.sort(rng.choice(N, 2 * N // 3, replace=False))
    scale = 0.5 + rng.random(N)

    def vector():
        v = np.zeros(N)
        v[active] = rng.standard_normal(len(active))
        return v

    events = []
    for n in range(steps):
        for attempt in range(2 if n == retried else 1):
            events.append(("start",))
            updates = 2 if n == retried and attempt == 0 else 3 + n % 2
            residuals = []
            for k in range(updates):
                x = vector()
                if n == dependent and k == 3:
                    r = (2.0 * residuals[-1] - residuals[-3]) + 1e-12 * vector()
                    x_tilde = x + scale * r
                else:
                    x_tilde = vector()
                residuals.append((x_tilde - x) / scale)
                events.append(("update", x, x_tilde))
            if not (n == retried and attempt == 0):
                events.append(("end", updates))
    return scale, events


def replay(acceleration: IQNILS, scale: np.ndarray, events, mutate_inputs: bool = False,
           copies: list | None = None) -> list[np.ndarray]:
    """The iterates of ``acceleration`` over ``events``; with ``mutate_inputs`` the caller
    overwrites its ``x`` and ``H(x)`` arrays right after every call (copies are passed);
    ``copies`` receives a copy of each iterate taken at once."""
    acceleration.initialize(N, scale)
    out = []
    for event in events:
        if event[0] == "start":
            acceleration.start_step()
        elif event[0] == "end":
            acceleration.end_step(event[1], False)
        else:
            x, x_tilde = event[1].copy(), event[2].copy()
            out.append(acceleration.update(x, x_tilde))
            if copies is not None:
                copies.append(out[-1].copy())
            if mutate_inputs:
                x.fill(np.nan)
                x_tilde.fill(-1e300)
    return out


def test_iterates_equal_those_of_the_previous_formulation_to_round_off() -> None:
    """Every iterate of every update within 1e-12 of ``max |x|`` of the earlier formulation's
    (NumPy, SciPy's ``qr_insert``, LAPACK), over reuse, the filter dropping a column, a
    retried step and the column cap: both are backward-stable orthogonal factorisations of
    the same columns (condition numbers of order ten here), so they agree to a few 1e-16;
    the bound leaves three orders of magnitude. The filter drops a column at the same
    updates in both (the iterate there is the same to round-off)."""
    for seed, max_columns in ((1, 100), (2, 7)):
        scale, events = coupling_sequence(seed)
        new = replay(IQNILS(max_columns=max_columns), scale, events)
        old = replay(PreviousIQNILS(max_columns=max_columns), scale, events)
        assert len(new) == len(old) == sum(e[0] == "update" for e in events)
        for a, b in zip(new, old, strict=True):
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def test_returned_iterates_and_model_do_not_alias_the_buffers() -> None:
    """Iterates kept by the caller stay as returned (checked against copies taken at once),
    and inputs overwritten after each call do not change later iterates (bitwise against a
    replay that leaves them alone)."""
    scale, events = coupling_sequence(3)
    copies: list[np.ndarray] = []
    kept = replay(IQNILS(), scale, events, copies=copies)
    for a, b in zip(kept, copies, strict=True):
        assert np.array_equal(a, b)
    mutated = replay(IQNILS(), scale, events, mutate_inputs=True)
    plain = replay(IQNILS(), scale, events)
    for a, b in zip(mutated, plain, strict=True):
        assert np.array_equal(a, b)


def test_iterate_is_the_least_squares_update_from_scratch() -> None:
    """In one step without reuse and without dependent columns, the ``k``-th iterate is
    ``H(x) + W·c`` with ``c = argmin ‖V·c + r‖`` over the columns so far (``numpy.linalg.lstsq``
    on the stacked columns, independent of the QR updates). Random columns of length 993 are
    well conditioned (condition number of order ten), so the two agree to a few 1e-16
    relative; 1e-12 of ``max |x|`` leaves three orders of magnitude of margin."""
    rng = np.random.default_rng(4)
    scale = 0.5 + rng.random(N)
    acceleration = IQNILS(reuse=0)
    acceleration.initialize(N, scale)
    acceleration.start_step()
    columns_v, columns_w = [], []
    previous = None
    for _ in range(6):
        x, x_tilde = rng.standard_normal(N), rng.standard_normal(N)
        got = acceleration.update(x, x_tilde)
        r = (x_tilde - x) / scale
        if previous is not None:
            columns_v.append(r - previous[0])
            columns_w.append(x_tilde - previous[1])
        previous = (r, x_tilde)
        if not columns_v:
            expected = x + 0.5 * (x_tilde - x)
        else:
            V, W = np.column_stack(columns_v), np.column_stack(columns_w)
            c = np.linalg.lstsq(V, -r, rcond=None)[0]
            expected = x_tilde + W @ c
        assert np.max(np.abs(got - expected)) <= 1e-12 * np.max(np.abs(expected))
