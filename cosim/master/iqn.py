"""Interface quasi-Newton with an inverse Jacobian from a least-squares model (IQN-ILS).

Degroote, Bathe & Vierendeels (2009), Comput. Struct. 87:793–801. With residual
``r = H(x) − x``, the columns ``V = [Δr]`` and ``W = [ΔH(x)]`` of the iterations so far give
``c = argmin ‖V·c + r‖`` (QR of ``V``) and the next iterate ``x = H(x) + W·c``. The first
iteration of a step, without columns, is a constant relaxation. Columns are built from scaled
residuals. Near-dependent columns are dropped (QR filter: a column whose ``|R_ii|`` is below
``filter_eps`` times its norm goes, newest kept first). Columns of the last ``reuse`` steps are
kept and used from the first iteration of the next step.

The columns live in preallocated arrays (:class:`ColumnStore`), and the QR factorisation of
the columns in use is updated rather than recomputed from one iteration to the next: the
newest column is inserted in front and columns that leave the model at the old end are cut
off. An update's vector work, the factorisation's update, the least-squares solve and the
next iterate are two compiled calls (:mod:`cosim.master.iqn_kernel`). The factorisation is
recomputed (:func:`filtered_least_squares`, LAPACK's Householder QR) when the filter drops a
column, when columns leave at the new end (a step retried), and every ``REFACTOR_EVERY``
updates, so that round-off does not accumulate in ``Q``. The scaled residual, the new
column pair and the copy of ``H(x)`` kept for the next column are formed in buffers
allocated once per :meth:`IQNILS.initialize`; an iterate returned is always a new array
(the caller may keep it), and the caller may change its ``x`` and ``H(x)`` after the call.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
from scipy.linalg import qr, qr_multiply, solve_triangular

from cosim.master.acceleration import Acceleration
from cosim.master.iqn_kernel import SOLVED, column_pair, least_squares_iterate

REFACTOR_EVERY = 128
"""Updates of the QR factorisation between two factorisations from scratch."""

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


class ColumnStore:
    """The columns ``Δr`` and ``ΔH(x)`` of IQN-ILS in preallocated arrays.

    Column ``p`` (an absolute index counting every column ever added, oldest first) is row
    ``p − base`` of ``V`` and ``W`` (shape (capacity, n), one column per row, so that a run of
    columns is one contiguous block). The live columns are ``first ≤ p < stop``; those of the
    current macro step are ``committed ≤ p < stop``. ``norms`` holds the Euclidean norm and
    ``nonzeros`` the number of non-zero entries of each ``V`` column.
    """

    def __init__(self, n: int, capacity: int) -> None:
        self.n = n
        self.V = np.empty((capacity, n))
        self.W = np.empty((capacity, n))
        self.norms = np.empty(capacity)
        self.nonzeros = np.empty(capacity, dtype=np.int64)
        self.base = self.first = self.committed = self.stop = 0

    def append(self, v: np.ndarray, w: np.ndarray) -> None:
        """Add a column pair at the new end (compacting or growing the arrays when full)."""
        i = self.reserve()
        self.V[i] = v
        self.W[i] = w
        self.commit(math.sqrt(v @ v), int(np.count_nonzero(v)))

    def reserve(self) -> int:
        """The array row of the next column (room made), for a caller that writes the pair
        into ``V`` and ``W`` itself and then calls :meth:`commit`."""
        if self.stop - self.base == len(self.V):
            self._make_room()
        return self.stop - self.base

    def commit(self, norm: float, nonzeros: int) -> None:
        """Add the column pair written into the row :meth:`reserve` gave, with the
        Euclidean norm and the non-zero count of its ``V`` column."""
        i = self.stop - self.base
        self.norms[i] = norm
        self.nonzeros[i] = nonzeros
        self.stop += 1

    def _make_room(self) -> None:
        live = slice(self.first - self.base, self.stop - self.base)
        size = self.stop - self.first
        capacity = len(self.V) if size < len(self.V) // 2 else 2 * len(self.V)
        for name in ("V", "W", "norms", "nonzeros"):
            old = getattr(self, name)
            new = old if capacity == len(old) else np.empty((capacity, *old.shape[1:]), old.dtype)
            new[:size] = old[live]
            setattr(self, name, new)
        self.base = self.first

    def rows(self, lo: int, hi: int) -> slice:
        """Array rows of the columns ``lo ≤ p < hi``."""
        return slice(lo - self.base, hi - self.base)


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
        # column counts of the earlier steps kept, newest first
        self._old: deque[int] = deque(maxlen=max(reuse, 0))
        self._store: ColumnStore | None = None
        # (lo, hi): the columns lo ≤ p < hi, all kept, newest first, whose QR factorisation
        # the buffers _Qt, _R hold (cosim.master.iqn_kernel's layout); None: none
        self._qr: tuple[int, int] | None = None
        self._qr_updates = 0

    def initialize(self, n: int, scale: np.ndarray, problem: Any = None) -> None:
        """Prepare for coupling vectors of length ``n``, without columns (those of an
        earlier problem are dropped)."""
        super().initialize(n, scale, problem)
        self._store = ColumnStore(n, max(2 * self.max_columns, 16))
        self._old.clear()
        self._qr = None
        rank = min(self.max_columns, n) + 1
        self._Qt = np.zeros((rank, n))
        self._R = np.zeros((rank, rank))
        self._r_buffers = (np.empty(n), np.empty(n))
        self._xt_buffer = np.empty(n)

    def start_step(self) -> None:
        self._r: np.ndarray | None = None
        store = self._store
        if store is not None and store.stop != store.committed:  # a step not ended: retried
            store.stop = store.committed
            self._qr = None

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        store = self._store
        # r and the previous r alternate between two preallocated buffers; the column pair
        # is written into the store's next row
        r = self._r_buffers[self._r is self._r_buffers[0]]
        if self._r is None:
            column_pair(x, x_tilde, self.scale, r, r, self._xt_buffer, r, r, False)
        else:
            i = store.reserve()
            squared, nonzeros = column_pair(x, x_tilde, self.scale, r, self._r,
                                            self._xt_buffer, store.V[i], store.W[i], True)
            store.commit(math.sqrt(squared), nonzeros)
        self._r = r
        lo = max(store.first, store.stop - self.max_columns)
        iterate = self._iterate(r, x_tilde, lo, store.stop) if lo < store.stop else None
        if iterate is None:
            return x + self.omega_init * (x_tilde - x)
        return iterate

    def _iterate(self, r: np.ndarray, x_tilde: np.ndarray, lo: int, hi: int
                 ) -> np.ndarray | None:
        """``H(x) + W·c`` with the least-squares coefficients of the columns ``lo ≤ p < hi``
        (zero for the columns the filter drops); ``None`` if it drops all of them. From the
        kept factorisation updated where it can be
        (:func:`~cosim.master.iqn_kernel.least_squares_iterate`), else from one formed
        anew."""
        store = self._store
        rows = store.rows(lo, hi)
        kept = self._kept_columns(lo, hi)
        if kept is not None:
            status, iterate = least_squares_iterate(
                self._Qt, self._R, kept, hi == self._qr[1] + 1, store.V, store.W,
                store.norms, store.nonzeros, rows.start, rows.stop, r, x_tilde,
                self.filter_eps)
            if status == SOLVED:
                self._qr = (lo, hi)
                self._qr_updates += 1
                return iterate
        V = store.V[rows][::-1].T
        c_kept, kept_columns = filtered_least_squares(V, r, self.filter_eps)
        self._qr = None
        k = hi - lo
        if len(kept_columns) == k:
            Q, R = qr(V, mode="economic", check_finite=False)
            self._Qt[:k] = Q.T
            self._R[:k, :k] = R
            self._qr = (lo, hi)
            self._qr_updates = 0
        if not len(kept_columns):
            return None
        c = np.zeros(k)
        c[kept_columns] = c_kept
        # c is ordered newest first, the rows of W oldest first
        return x_tilde + c[::-1] @ store.W[rows]

    def _kept_columns(self, lo: int, hi: int) -> int | None:
        """How many of the kept factorisation's columns (the newest) serve the columns
        ``lo ≤ p < hi``, the newest of which may be new; ``None`` when it must be formed anew:
        none kept, columns gone at the new end, the update count reached."""
        if self._qr is None or self._qr_updates >= REFACTOR_EVERY:
            return None
        lo_qr, hi_qr = self._qr
        if not (lo_qr <= lo < hi_qr and hi_qr <= hi <= hi_qr + 1):
            return None
        return hi_qr - lo

    def end_step(self, iterations: int, converged: bool) -> None:
        store = self._store
        if store is None:
            return
        count = store.stop - store.committed
        if self.reuse > 0 and count:
            if len(self._old) == self._old.maxlen:
                store.first += self._old[-1]
            self._old.appendleft(count)
            store.committed = store.stop
        else:  # the step's columns are not kept
            store.stop = store.committed
            if count:
                self._qr = None
        if store.first == store.committed:
            self._qr = None
