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
from scipy.linalg import qr, solve_triangular

from cosim.master.acceleration import Acceleration


def qr_filter(V: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Economic QR of ``V`` after dropping near-dependent columns.

    Returns ``(Q, R, kept)`` with ``kept`` the indices of the columns kept, in order. At most
    as many columns as rows are kept (the first ones: the newest).
    """
    kept = np.arange(min(V.shape))
    while True:
        Q, R = qr(V[:, kept], mode="economic")
        norms = np.linalg.norm(V[:, kept], axis=0)
        bad = np.flatnonzero(np.abs(np.diag(R)) < eps * np.maximum(norms, 1e-300))
        if not len(bad):
            return Q, R, kept
        kept = np.delete(kept, bad[0])
        if not len(kept):
            return Q[:, :0], R[:0, :0], kept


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
        Q, R, kept = qr_filter(np.column_stack(V), self.filter_eps)
        if not len(kept):
            return x + self.omega_init * (x_tilde - x)
        c = solve_triangular(R, -(Q.T @ r))
        return x_tilde + np.column_stack(W)[:, kept] @ c

    def end_step(self, iterations: int, converged: bool) -> None:
        if self.reuse > 0 and self._V:
            self._old.appendleft((self._V, self._W))
