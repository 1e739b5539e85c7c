"""Secant pairs of the contact solve, carried from step to step.

The contact solve finds the forces F with residual ``R(F) = F − F_v(r(F)) = 0`` on the
active force components (:mod:`cosim.monolithic.system`). Its Newton matrix
``J₀ = I − D·G`` is kept across steps (:class:`~cosim.monolithic.compliance.NewtonMatrix`),
with a compliance ``G`` of earlier contact points and vehicle sensitivities ``D`` of earlier
states. Every evaluation after a step's first gives a pair: the force difference ``s`` (the
Newton step taken) and the residual difference ``w``. With the pairs as the columns of
``S`` and ``W``, the multi-secant update of the whole Jacobian

    J = J₀ + (W − J₀·S)·(SᵀS)⁻¹·Sᵀ

satisfies ``J·S = W`` and equals ``J₀`` on the directions orthogonal to the pairs. Its
inverse, by the Woodbury identity with ``A = S − J₀⁻¹·W``, is applied as

    J⁻¹·r = x₀ + A·(Sᵀ·(S − A))⁻¹·Sᵀ·x₀,    x₀ = J₀⁻¹·r,

one solve with the kept factors for ``x₀`` and one for each new pair's column of
``B = J₀⁻¹·W = S − A``, no factorisation of the pairs: a k × k solve with
``Sᵀ·(S − A) = Sᵀ·B``, whose rows and columns are added with the pairs (the arithmetic
besides the solves compiled, :mod:`cosim.monolithic.secant_kernel`). The pairs of the
steps before are kept (the residual map of one step differs little from that of the next) up
to :data:`KEEP`, in the :class:`~cosim.monolithic.state.MonolithicState`, for steps of the
same size on the same active components; they only speed up the iteration (the residual
decides convergence).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cosim.monolithic.compliance import NewtonMatrix
from cosim.monolithic.secant_kernel import corrected_step

__all__ = ["KEEP", "SecantPairs"]

KEEP = 16
"""The newest pairs a :class:`SecantPairs` keeps. On the paper case (tolerance 1e-5, the
carried pairs in a step's first Newton step) 4, 8, 16, 24 and 32 gave 2.441, 2.385, 2.336,
2.352 and 2.384 evaluations a step, against 2.598 without carried pairs, as with the
bridge-only secant correction they replace (``docs/performance.md``)."""


class SecantPairs:
    """The newest differences of a contact solve's iterates, oldest first.

    Never changed once made (a value: its arrays are not written after it is made, and
    :meth:`added` and :meth:`step` return new pairs), so that a state holding them repeats
    a step retried from it.

    Attributes
    ----------
    rows
        Indices of the active force components the pairs are on (into the flattened
        (n, 3) forces), shape (m,).
    h
        Step size [s] of the steps they come from.
    s
        Force differences [N], one pair a row, shape (k, m), k ≤ :data:`KEEP`.
    w
        The residual differences [N] of the same evaluations, shape (k, m).
    b
        ``J₀⁻¹·w`` of the first ``len(b)`` pairs, for the factors of :attr:`newton`
        [N], shape (j, m), j ≤ k (the newer ones are solved when first used).
    sb
        ``Sᵀ·B`` of those j pairs, ``sb[i, l] = s_i · b_l`` [N²], shape (j, j).
    newton
        The Newton matrix ``J₀`` :attr:`b` was solved with (None: ``b`` is empty).
    x
        ``J₀⁻¹`` of the residual of the last :meth:`step`, with the factors of
        :attr:`newton` (None before one): with the next residual's, the ``J₀⁻¹·w`` of the
        pair between them, without a solve of its own (the solve is linear).
    """

    __slots__ = ("b", "h", "newton", "rows", "s", "sb", "w", "x")

    def __init__(self, rows: NDArray, h: float, s: NDArray, w: NDArray, b: NDArray,
                 sb: NDArray, newton: NewtonMatrix | None = None,
                 x: NDArray | None = None) -> None:
        self.rows, self.h, self.s, self.w, self.b, self.sb = rows, h, s, w, b, sb
        self.newton, self.x = newton, x

    @classmethod
    def empty(cls, rows: NDArray, h: float) -> SecantPairs:
        """No pairs, on the active components ``rows`` for steps of size ``h`` [s]."""
        none = np.zeros((0, len(rows)))
        return cls(rows, float(h), none, none, none, np.zeros((0, 0)))

    def __len__(self) -> int:
        return len(self.s)

    def serve(self, rows: NDArray, h: float) -> bool:
        """Whether they are of the active components ``rows`` and the step size ``h`` [s]."""
        return self.h == h and np.array_equal(self.rows, rows)

    def added(self, d_forces: NDArray, d_residual: NDArray) -> SecantPairs:
        """These pairs and a new one, the oldest dropped beyond :data:`KEEP`:
        ``d_forces`` [N] the change of the iterate, ``d_residual`` [N] that of its residual
        (both (m,))."""
        drop = max(len(self) + 1 - KEEP, 0)
        s = np.concatenate((self.s[drop:], d_forces[None]))
        w = np.concatenate((self.w[drop:], d_residual[None]))
        sb = np.ascontiguousarray(self.sb[drop:, drop:])  # one array layout for the kernel
        return SecantPairs(self.rows, self.h, s, w, self.b[drop:], sb, self.newton, self.x)

    def step(self, newton: NewtonMatrix, residual: NDArray, follows: bool,
             newest: int = KEEP) -> tuple[NDArray, SecantPairs]:
        """The Newton step ``J⁻¹·residual`` [N] (m,) of the updated Jacobian on the factors
        of ``newton`` (which cover the same rows), and the pairs for the next call: every
        pair's ``b`` solved with ``newton``.

        ``follows``: whether the newest pair was added from the residual of the last call
        to this one's (its ``J₀⁻¹·w`` is then the difference of the two calls' ``J₀⁻¹`` of
        their residuals when both are of ``newton``; else every pair without ``b`` is
        solved). The ``newest`` pairs enter, at most k and m (more than m would be
        dependent); none: the step of ``J₀`` alone, as when ``Sᵀ·B`` is singular (a zero
        pivot in its elimination).
        """
        x0 = newton.solve(residual)
        s, b, sb = self.s, self.b, self.sb
        if newton is not self.newton:
            b, sb = b[:0], sb[:0, :0]
        j, k = len(b), len(s)
        if j == k:
            fresh = s[:0]
        elif k - j == 1 and follows and newton is self.newton and self.x is not None:
            fresh = (x0 - self.x)[None]
        elif k - j == 1:  # a vector: LAPACK's solve of one column is the faster
            fresh = newton.solve(self.w[-1])[None]
        else:
            fresh = np.ascontiguousarray(newton.solve(self.w[j:].T).T)
        step, b, sb, _ = corrected_step(x0, s, b, sb, fresh, min(k, len(residual), newest))
        return step, SecantPairs(self.rows, self.h, s, self.w, b, sb, newton, x0)
