"""Interface quasi-Newton with an inverse Jacobian from a least-squares model (IQN-ILS).

Degroote, Bathe & Vierendeels (2009), Comput. Struct. 87:793–801. With residual
``r = H(x) − x``, the columns ``V = [Δr]`` and ``W = [ΔH(x)]`` of the iterations so far give
``c = argmin ‖V·c + r‖`` (QR of ``V``) and the next iterate ``x = H(x) + W·c``. The first
iteration of a step, without columns, is a constant relaxation. Columns are built from scaled
residuals. Near-dependent columns are dropped (QR filter: a column whose ``|R_ii|`` is below
``filter_eps`` times its norm goes, newest kept first). Columns of the last ``reuse`` steps are
kept and used from the first iteration of the next step.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.linalg import qr_multiply, solve_triangular

from cosim.master.acceleration import Acceleration


def filtered_least_squares(V: np.ndarray, r: np.ndarray, eps: float
                           ) -> tuple[np.ndarray, np.ndarray]:
    """``c = argmin ‖V[:, kept]·c + r‖`` after dropping near-dependent columns of ``V``.

    Returns ``(c, kept)``, ``kept`` the indices of the columns kept, in order. A column goes
    when its ``|R_ii|`` in the economic QR of the kept columns is below ``eps`` times its norm
    (the first such column, then the QR is redone); at most as many columns as rows are kept
    (the first ones: the newest). Rows of ``V`` that are zero in every column do not change
    ``c`` and are left out of the factorisation, and ``Qᵀr`` is applied from the Householder
    reflectors without forming ``Q``.
    """
    rows = np.flatnonzero(np.any(V, axis=1))
    V, r = V[rows], r[rows]
    kept = np.arange(min(V.shape))
    norms = np.linalg.norm(V, axis=0)
    while len(kept):
        qtr, R = qr_multiply(V[:, kept], r, mode="right")
        bad = np.flatnonzero(np.abs(np.diag(R)) < eps * np.maximum(norms[kept], 1e-300))
        if not len(bad):
            return solve_triangular(R, -qtr), kept
        kept = np.delete(kept, bad[0])
    return np.zeros(0), kept


class IQNILS(Acceleration):
    """IQN-ILS with QR filtering and reuse of columns from earlier steps.

    Parameters
    ----------
    omega_init
        Relaxation of an iteration without columns.
    reuse
        Number of earlier macro steps whose columns are kept.
    filter_eps
        Threshold of the QR filter.
    max_columns
        Cap on the number of columns (the oldest go first).
    """

    name = "iqn-ils"

    def __init__(self, omega_init: float = 0.5, reuse: int = 8, filter_eps: float = 1e-8,
                 max_columns: int = 100) -> None:
        self.omega_init = omega_init
        self.reuse = reuse
        self.filter_eps = filter_eps
        self.max_columns = max_columns
        self._old: deque[tuple[list[np.ndarray], list[np.ndarray]]] = deque(maxlen=max(reuse, 0))

    def start_step(self) -> None:
        self._r: np.ndarray | None = None
        self._xt: np.ndarray | None = None
        self._V: list[np.ndarray] = []
        self._W: list[np.ndarray] = []

    def _columns(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        V, W = list(self._V), list(self._W)
        for old_v, old_w in self._old:
            V += old_v
            W += old_w
        return V[: self.max_columns], W[: self.max_columns]

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = (x_tilde - x) / self.scale
        if self._r is not None:
            self._V.insert(0, r - self._r)
            self._W.insert(0, x_tilde - self._xt)
        self._r, self._xt = r, x_tilde.copy()
        V, W = self._columns()
        if not V:
            return x + self.omega_init * (x_tilde - x)
        c, kept = filtered_least_squares(np.column_stack(V), r, self.filter_eps)
        if not len(kept):
            return x + self.omega_init * (x_tilde - x)
        return x_tilde + np.column_stack(W)[:, kept] @ c

    def end_step(self, iterations: int, converged: bool) -> None:
        if self.reuse > 0 and self._V:
            self._old.appendleft((self._V, self._W))
