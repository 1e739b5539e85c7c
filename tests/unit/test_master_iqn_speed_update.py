"""IQN-ILS with columns kept in place and an updated QR against the formulation it replaces.

The reference below is the earlier implementation: every update stacks all columns, leaves
out the all-zero rows and factorises the kept columns from scratch (Householder QR, ``Qᵀr``
from the reflectors, triangular solve). The present one inserts the newest column into the
kept factorisation (``scipy.linalg.qr_insert``) and cuts old columns off its end. Both solve
the same least-squares problems with backward-stable orthogonal factorisations, so iterates
agree to round-off: a few 1e-16 relative to ``|x|`` on well-conditioned columns, and the bounds
below (1e-12) leave a margin of two to three orders of magnitude for the condition of the
column sets (random columns of length 993, condition number of order ten).

The input sequence mimics the paper case: a coupling vector of 993 entries of which about
half are idle (zero in every column), 2–3 columns per macro step, reuse of old steps (the
oldest step dropping out), the ``max_columns`` cap, a new column that is a combination of
two earlier ones (the QR filter drops the older of them), and a step that is started again
without being ended (a retried macro step).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from cosim.master.iqn import IQNILS, filtered_least_squares

N = 993


class ReferenceIQNILS:
    """The earlier ``IQNILS`` (copied unchanged; also records the columns it used). Its
    from-scratch least squares is ``filtered_least_squares``, which the present class keeps
    for its refactorisations and which ``test_master_accelerations.py`` checks against
    ``numpy.linalg.lstsq``."""

    def __init__(self, omega_init=0.5, reuse=8, filter_eps=1e-8, max_columns=100):
        self.omega_init = omega_init
        self.reuse = reuse
        self.filter_eps = filter_eps
        self.max_columns = max_columns
        self._old = deque(maxlen=max(reuse, 0))
        self.used = []  # per update: (number of columns, number kept)

    def initialize(self, n, scale):
        self.scale = np.asarray(scale, dtype=float)

    def start_step(self):
        self._r = None
        self._xt = None
        self._V = []
        self._W = []

    def _columns(self):
        V, W = list(self._V), list(self._W)
        for old_v, old_w in self._old:
            V += old_v
            W += old_w
        return V[: self.max_columns], W[: self.max_columns]

    def update(self, x, x_tilde):
        r = (x_tilde - x) / self.scale
        if self._r is not None:
            self._V.insert(0, r - self._r)
            self._W.insert(0, x_tilde - self._xt)
        self._r, self._xt = r, x_tilde.copy()
        V, W = self._columns()
        if not V:
            self.used.append((0, 0))
            return x + self.omega_init * (x_tilde - x)
        c, kept = filtered_least_squares(np.column_stack(V), r, self.filter_eps)
        self.used.append((len(V), len(kept)))
        if not len(kept):
            return x + self.omega_init * (x_tilde - x)
        return x_tilde + np.column_stack(W)[:, kept] @ c

    def end_step(self, iterations, converged):
        if self.reuse > 0 and self._V:
            self._old.appendleft((self._V, self._W))


def coupling_sequence(seed: int, steps: int = 12, retried: int = 9,
                      dependent: dict[tuple[int, int], float] | None = None):
    """Events ``("start",)``, ``("update", x, x_tilde)``, ``("end", k)`` of a run.

    Half the rows are idle (zero in ``x`` and ``x_tilde``); macro step ``n`` has 3 or 4
    updates (2 or 3 new columns). At update ``k`` of step ``n`` for each ``(n, k): noise``
    of ``dependent`` (default: exactly at (7, 3), and at (3, 3) with a perturbation of 1e-10
    per entry) the new residual difference is the sum of the two previous ones plus the
    noise, so the column set holds a (nearly) dependent triple: the exact one is refused by
    ``qr_insert``, the perturbed one is accepted and then caught by the filter. Step
    ``retried`` is started, iterated twice and started again without ``end``.
    """
    dependent = {(7, 3): 0.0, (3, 3): 1e-10} if dependent is None else dependent
    rng = np.random.default_rng(seed)
    active = np.sort(rng.choice(N, N // 2, replace=False))
    scale = 1.0 + rng.random(N)

    def vector():
        v = np.zeros(N)
        v[active] = rng.standard_normal(len(active))
        return v

    events = [("scale", scale)]
    for n in range(steps):
        attempts = 2 if n == retried else 1
        for attempt in range(attempts):
            events.append(("start",))
            updates = 2 if attempt < attempts - 1 else 3 + n % 2
            residuals = []
            for k in range(updates):
                x = vector()
                if (n, k) in dependent:
                    r = residuals[-1] + (residuals[-1] - residuals[-2]) + (
                        residuals[-2] - residuals[-3]) + dependent[n, k] * vector()
                    x_tilde = x + scale * r
                else:
                    x_tilde = vector()
                residuals.append((x_tilde - x) / scale)
                events.append(("update", x, x_tilde))
            if attempt == attempts - 1:
                events.append(("end", updates + 1))
    return events


def drive(acceleration, events):
    """Feed the events to an acceleration; the iterates it returns, one per update."""
    out = []
    for event in events:
        if event[0] == "scale":
            acceleration.initialize(N, event[1])
        elif event[0] == "start":
            acceleration.start_step()
        elif event[0] == "update":
            out.append(acceleration.update(event[1], event[2]))
        else:
            acceleration.end_step(event[1], True)
    return out


@pytest.mark.parametrize("options", [
    {"reuse": 8, "max_columns": 100},   # the paper case's settings: all columns of 8 steps
    {"reuse": 3, "max_columns": 100},   # old steps drop out of the model
    {"reuse": 8, "max_columns": 7},     # the cap cuts the oldest columns
    {"reuse": 8, "max_columns": 4},     # 4 of up to 24 live columns used: storage grows
    {"reuse": 0, "max_columns": 100},   # no reuse
])
def test_iterates_equal_the_reference_to_round_off(options):
    """Same iterates as the earlier implementation over 12 macro steps (44 updates): largest
    difference below 1e-12 of the largest entry of the iterate, and below 1e-11 of the
    largest entry of the quasi-Newton correction ``x_next − x_tilde`` (see the module
    docstring for the margin). The reference's filter drops a column at the dependent
    update, and the cap and reuse limits are active, so those paths are compared too."""
    events = coupling_sequence(seed=4)
    reference = ReferenceIQNILS(**options)
    expected = drive(reference, events)
    actual = drive(IQNILS(**options), events)
    updates = [e for e in events if e[0] == "update"]
    assert len(actual) == len(expected) == len(updates)
    dropped = [used for used, kept in reference.used if kept < used]
    assert len(dropped) >= 2, "the filter must act at both dependent updates"
    if options["max_columns"] < 100:
        assert max(used for used, _ in reference.used) == options["max_columns"]
    for (_, _, x_tilde), x_ref, x_new in zip(updates, expected, actual, strict=True):
        difference = np.abs(x_new - x_ref).max()
        assert difference <= 1e-12 * np.abs(x_ref).max()
        assert difference <= 1e-11 * max(np.abs(x_ref - x_tilde).max(), 1e-300)


def independent_columns(events, reuse):
    """Per update: the columns ``V`` and ``W`` (newest first) the model uses, built from the
    events by the definition (differences of successive scaled residuals and of successive
    ``x_tilde`` within a step; the last ``reuse`` steps with columns kept)."""
    scale = events[0][1]
    old: list[tuple[list, list]] = []
    out = []
    for event in events[1:]:
        if event[0] == "start":
            V, W, previous = [], [], None
        elif event[0] == "update":
            x, x_tilde = event[1], event[2]
            r = (x_tilde - x) / scale
            if previous is not None:
                V.insert(0, r - previous[0])
                W.insert(0, x_tilde - previous[1])
            previous = (r, x_tilde)
            out.append((list(V) + [v for vs, _ in old for v in vs],
                        list(W) + [w for _, ws in old for w in ws], r))
        elif V:
            old = [(V, W), *old][:reuse]
    return out


def test_iterates_solve_the_least_squares_problem_of_the_kept_columns():
    """``x_next = x_tilde + W·c`` with ``c = argmin ‖V·c + r‖`` by ``numpy.linalg.lstsq``
    (SVD) for the columns kept; from the dependent update on, while the three columns are in
    the model, the filter keeps the combination and the newer of the two it combines and
    drops the older one (its ``|R_ii|`` is round-off or 1e-10 of its norm, far below the
    threshold 1e-8). Relative agreement 1e-10 of the correction: both are backward stable,
    the condition numbers of these column sets are below 1e3."""
    events = coupling_sequence(seed=11)
    updates = [e for e in events if e[0] == "update"]
    actual = drive(IQNILS(reuse=8), events)
    checked_dependent = False
    for (_, _, x_tilde), (V, W, r), x_new in zip(
            updates, independent_columns(events, 8), actual, strict=True):
        if not V:
            continue
        V, W = np.column_stack(V), np.column_stack(W)
        # a column that is the sum of the next two (older) ones: the older of those goes
        dropped = [j + 2 for j in range(V.shape[1] - 2)
                   if np.allclose(V[:, j], V[:, j + 1] + V[:, j + 2], rtol=0, atol=1e-8)]
        kept = np.delete(np.arange(V.shape[1]), dropped)
        checked_dependent |= bool(dropped)
        assert np.linalg.cond(V[:, kept]) < 1e3
        c = np.linalg.lstsq(V[:, kept], -r, rcond=None)[0]
        correction = W[:, kept] @ c
        np.testing.assert_allclose(x_new - x_tilde, correction,
                                   rtol=0, atol=1e-10 * np.abs(correction).max())
    assert checked_dependent


def test_a_dependent_column_is_filtered_and_its_successors_kept():
    """Columns v1, v2, v1 + v2 given in that order (newest first: v1 + v2, v2, v1): the
    filter drops v1, the only one dependent on the columns before it, and the next iterate
    is the least-squares one of the remaining two (lstsq, 1e-12 relative: two random
    columns, condition number of order one)."""
    rng = np.random.default_rng(2)
    n = 40
    acceleration = IQNILS(reuse=0)
    acceleration.initialize(n, np.ones(n))
    acceleration.start_step()
    residuals = [rng.standard_normal(n), rng.standard_normal(n), rng.standard_normal(n)]
    residuals.append(residuals[2] + (residuals[2] - residuals[1]) + (residuals[1] - residuals[0]))
    x_tildes = [rng.standard_normal(n) for _ in residuals]
    for r, x_tilde in zip(residuals, x_tildes, strict=True):
        x_next = acceleration.update(x_tilde - r, x_tilde)
    V = np.column_stack([residuals[3] - residuals[2], residuals[2] - residuals[1]])
    W = np.column_stack([x_tildes[3] - x_tildes[2], x_tildes[2] - x_tildes[1]])
    c = np.linalg.lstsq(V, -residuals[3], rcond=None)[0]
    np.testing.assert_allclose(x_next, x_tildes[3] + W @ c, rtol=1e-12)


def test_iterates_equal_the_reference_over_a_long_run_of_updated_factorisations():
    """40 macro steps (140 updates) without dependent columns: the factorisation is updated
    in place at every update, cut at the old end at every new step and recomputed only
    periodically, so round-off of the updates accumulates in between; the iterates still
    agree with the reference to 1e-12 of ``|x|`` and 1e-11 of the correction (module
    docstring). No column is filtered, so the reference used every column."""
    events = coupling_sequence(seed=7, steps=40, retried=-1, dependent={})
    reference = ReferenceIQNILS(reuse=8)
    expected = drive(reference, events)
    actual = drive(IQNILS(reuse=8), events)
    assert all(kept == used for used, kept in reference.used)
    updates = [e for e in events if e[0] == "update"]
    assert len(updates) == 140
    for (_, _, x_tilde), x_ref, x_new in zip(updates, expected, actual, strict=True):
        difference = np.abs(x_new - x_ref).max()
        assert difference <= 1e-12 * np.abs(x_ref).max()
        assert difference <= 1e-11 * max(np.abs(x_ref - x_tilde).max(), 1e-300)
