"""Newmark average-acceleration integration (γ = 1/2, β = 1/4) of M·ü + C·u̇ + K·u = F.

Unconditionally stable, second-order accurate and free of numerical damping. The load F is
taken at the end of the step. Two implementations share the formulas:

- :class:`FullIntegrator`: sparse matrices, the effective stiffness K + M/(βh²) + γC/(βh)
  factorised once per step size (``scipy.sparse.linalg.splu``) and cached, a step solving
  with those factors by compiled triangular solves (:mod:`bridge_fmu.sparse_solve`); the
  force-independent terms of a step (:class:`StepStart`, formed in one compiled call) are
  kept for the last start state and step size, since the iterations of a coupled step start
  from the same state;
- :class:`ModalIntegrator`: uncoupled modal equations η̈ + c_i·η̇ + ω_i²·η = φ_iᵀ·F, with
  modal damping c_i = α + β·ω_i² (exact for Rayleigh damping), vectorised over modes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit
from numpy.typing import NDArray

from bridge_fmu.sparse_solve import FactorSolve, compressed_arrays
from bridge_fmu.step_kernel import read_only

__all__ = ["FullIntegrator", "ModalIntegrator", "NewmarkCoefficients", "StepStart", "immutable",
           "packed_compliance"]

GAMMA = 0.5
BETA = 0.25
#: largest model (independent dofs) whose effective stiffness is inverted densely for the
#: rail compliance (2500 dofs: 50 MB per step size)
DENSE_INVERSE_LIMIT = 2500


@dataclass(frozen=True)
class NewmarkCoefficients:
    """Step-size dependent coefficients of the displacement form, for a step h [s]."""

    h: float

    @property
    def a0(self) -> float:
        """1/(βh²): ∂ü₁/∂u₁."""
        return 1.0 / (BETA * self.h**2)

    @property
    def a1(self) -> float:
        """γ/(βh): ∂u̇₁/∂u₁."""
        return GAMMA / (BETA * self.h)

    def predictors(self, u: NDArray, v: NDArray, a: NDArray) -> tuple[NDArray, NDArray]:
        """(M-term, C-term) vectors of the right-hand side: a0·u + v/(βh) + (1/(2β) − 1)·a and
        a1·u + (γ/β − 1)·v + h/2·(γ/β − 2)·a."""
        h = self.h
        pm = self.a0 * u + v / (BETA * h) + (0.5 / BETA - 1.0) * a
        pc = self.a1 * u + (GAMMA / BETA - 1.0) * v + 0.5 * h * (GAMMA / BETA - 2.0) * a
        return pm, pc

    def update(
        self, u0: NDArray, v0: NDArray, a0: NDArray, u1: NDArray
    ) -> tuple[NDArray, NDArray]:
        """End-of-step (velocity, acceleration) from the new displacement."""
        h = self.h
        acc = self.a0 * (u1 - u0) - v0 / (BETA * h) - (0.5 / BETA - 1.0) * a0
        vel = v0 + h * ((1.0 - GAMMA) * a0 + GAMMA * acc)
        return vel, acc


@dataclass(frozen=True, eq=False)
class StepStart:
    """Force-independent terms of a full Newmark step from one state with one step size.

    Each term is evaluated as in :meth:`NewmarkCoefficients.predictors` and
    :meth:`NewmarkCoefficients.update` and combined in the same order, so a step through
    these terms is bitwise identical to the step without them.

    Attributes
    ----------
    u, v, a
        The start state (n,), held so that its identity names it: the arrays must not be
        changed while they are used as a key (:meth:`FullIntegrator.step` keys only
        read-only arrays that own their data).
    h
        Step size [s].
    mass_term, damping_term
        M·pm and C·pc of the right-hand side (n,) [N, N·m].
    velocity_term, acceleration_term, rate_term
        v₀/(βh), (1/(2β) − 1)·a₀ and (1 − γ)·a₀ of the end-of-step update (n,).
    """

    u: NDArray
    v: NDArray
    a: NDArray
    h: float
    mass_term: NDArray
    damping_term: NDArray
    velocity_term: NDArray
    acceleration_term: NDArray
    rate_term: NDArray

    def starts(self, u: NDArray, v: NDArray, a: NDArray, h: float) -> bool:
        """Whether these are the terms of a step of size h from the arrays (u, v, a)."""
        return self.u is u and self.v is v and self.a is a and self.h == h


def immutable(x: NDArray) -> bool:
    """Whether x is read-only and owns its data (no writeable base can change it)."""
    return x.base is None and not x.flags.writeable


class FullIntegrator:
    """Newmark on the full sparse system.

    Parameters
    ----------
    stiffness, mass, damping
        K, M, C on the independent dofs, sparse (n, n).
    """

    def __init__(self, stiffness: sp.spmatrix, mass: sp.spmatrix, damping: sp.spmatrix) -> None:
        self.stiffness = stiffness.tocsc()
        self.mass = mass.tocsr()
        self.damping = damping.tocsr()
        self._mass_csr = compressed_arrays(self.mass)
        self._damping_csr = compressed_arrays(self.damping)
        self._lu: dict[float, spla.SuperLU] = {}
        self._solvers: dict[float, FactorSolve] = {}
        self._inverse: dict[float, NDArray] = {}
        self._start: StepStart | None = None

    def factor(self, h: float) -> spla.SuperLU:
        """LU factors of the effective stiffness for step h, cached per step size."""
        lu = self._lu.get(h)
        if lu is None:
            c = NewmarkCoefficients(h)
            k_eff = (self.stiffness + c.a0 * self.mass + c.a1 * self.damping).tocsc()
            lu = spla.splu(k_eff)
            if len(self._lu) > 8:
                self._lu.clear()
                self._solvers.clear()
            self._lu[h] = lu
        return lu

    def solver(self, h: float) -> FactorSolve:
        """One-right-hand-side solves with :meth:`factor`'s factors, cached per step size."""
        solver = self._solvers.get(h)
        if solver is None:
            solver = self._solvers[h] = FactorSolve(self.factor(h))
        return solver

    def step(
        self, u: NDArray, v: NDArray, a: NDArray, force: NDArray, h: float
    ) -> tuple[NDArray, NDArray, NDArray]:
        """One step with the end-of-step load ``force`` (n,); returns (u, v, a) at its end.

        The force-independent terms (:class:`StepStart`) of the last start state are reused
        when (u, v, a) are the same read-only arrays owning their data and h the same step
        size (the iterations of a coupled step); other arrays (writeable ones, views) are
        never taken as a key, since they could have been changed in place since. The
        result is the same either way, bit for bit.
        """
        start = self.start(u, v, a, h)
        rhs = force + start.mass_term + start.damping_term
        u1 = self.solver(h).solve(rhs)
        acc = NewmarkCoefficients(h).a0 * (u1 - u) - start.velocity_term \
            - start.acceleration_term
        v1 = v + h * (start.rate_term + GAMMA * acc)
        return u1, v1, acc

    def start(self, u: NDArray, v: NDArray, a: NDArray, h: float) -> StepStart:
        """The force-independent terms of a step of size h [s] from (u, v, a): those of the
        last start state when (u, v, a) are the same read-only arrays owning their data and
        h the same (kept then), else :meth:`step_start`'s."""
        start = self._start
        if start is None or not start.starts(u, v, a, h):
            start = self.step_start(u, v, a, h)
            if all(immutable(x) for x in (u, v, a)):
                self._start = start
        return start

    def step_start(self, u: NDArray, v: NDArray, a: NDArray, h: float) -> StepStart:
        """The force-independent terms of a step of size h [s] from (u, v, a) (n,): M·pm and
        C·pc of :meth:`NewmarkCoefficients.predictors`, v/(βh), (1/(2β) − 1)·a and (1 − γ)·a,
        in one compiled call (for float64 states the NumPy and SciPy operations in their
        order, bit for bit; other states are taken as float64). ValueError for arrays of
        another shape than (n,)."""
        n = self.mass.shape[0]
        if not np.shape(u) == np.shape(v) == np.shape(a) == (n,):
            raise ValueError(f"the state's u, v and a must have shape ({n},), got "
                             f"{np.shape(u)}, {np.shape(v)} and {np.shape(a)}")
        c = NewmarkCoefficients(h)
        terms = _step_terms(*self._mass_csr, *self._damping_csr, read_only(u), read_only(v),
                            read_only(a), float(c.a0), float(c.a1), float(BETA * h),
                            0.5 / BETA - 1.0, GAMMA / BETA - 1.0,
                            float(0.5 * h * (GAMMA / BETA - 2.0)), 1.0 - GAMMA)
        return StepStart(u, v, a, h, *terms)

    def solve_load(self, h: float, loads: NDArray) -> NDArray:
        """∂u₁/∂F·loads: response of the end-of-step displacement to load columns (n, k)."""
        return self.factor(h).solve(np.asarray(loads, float))

    def inverse(self, h: float) -> NDArray:
        """Dense inverse of the effective stiffness for step h, (n, n), cached per step size.

        For many sparse load columns (the rail compliance: three per contact point, each on
        the twelve dofs of one element) one product with the inverse is several times
        cheaper than a triangular solve per column.
        """
        inv = self._inverse.get(h)
        if inv is None:
            inv = self.factor(h).solve(np.eye(self.stiffness.shape[0]))
            if len(self._inverse) > 2:
                self._inverse.clear()
            self._inverse[h] = inv
        return inv

    def sparse_load_response(self, h: float, loads: sp.spmatrix) -> NDArray:
        """∂u₁/∂F·loads for sparse load columns (n, k), as a dense (n, k) array: through the
        cached inverse up to :data:`DENSE_INVERSE_LIMIT` dofs, by solves beyond."""
        if self.stiffness.shape[0] > DENSE_INVERSE_LIMIT:
            return self.solve_load(h, loads.toarray())
        return (sp.csr_matrix(loads.T) @ self.inverse(h).T).T

    def initial_acceleration(self, force: NDArray) -> NDArray:
        """M⁻¹·F, the acceleration of the structure at rest under the load F."""
        return spla.spsolve(self.mass.tocsc(), force)

    def operator_compliance(self, h: float, indptr: NDArray, indices: NDArray,
                            data: NDArray, rows: NDArray) -> NDArray:
        """The compliance between the rows ``rows`` (k,) of a stacked operator's first
        block and those rows of each of its three blocks, (3, k, k): entry (b, i, j) is
        ``B_b[rows[i]]·∂u₁/∂F·B_0[rows[j]]ᵀ``, the reading of row ``rows[i]`` of block b
        under the load pattern of row ``rows[j]`` of block 0.

        The operator is (3m, n) in CSR arrays (``indptr`` of 3m + 1 entries), the blocks its
        rows 0..m−1, m..2m−1 and 2m..3m−1. Up to :data:`DENSE_INVERSE_LIMIT` dofs one
        compiled call on the columns of the cached inverse: the sums of
        :meth:`sparse_load_response` and of the blocks' sparse products with it, term by
        term in the same order (bit for bit); beyond, those products themselves (solves)."""
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        m = (len(indptr) - 1) // 3
        if self.stiffness.shape[0] > DENSE_INVERSE_LIMIT:
            stacked = sp.csr_matrix((data, indices, indptr),
                                    shape=(3 * m, self.stiffness.shape[0]))
            response = self.sparse_load_response(h, stacked[rows].T)
            return np.stack([(stacked[b * m + rows] @ response) for b in range(3)])
        return _operator_compliance(self.inverse(h), indptr, indices, data, rows, m)


@njit(cache=True)
def _operator_compliance(inverse, indptr, indices, data, rows, m):
    """Kernel of :meth:`FullIntegrator.operator_compliance` (``inverse`` (n, n), F-ordered:
    its columns contiguous). The response to load row j is summed over the whole columns
    of its dofs (contiguous, in the row's stored order from zero, as a CSR product with
    K⁻ᵀ sums it), then read at the dofs the rows touch."""
    k = rows.shape[0]
    n = inverse.shape[0]
    response = np.zeros((k, n))
    for j in range(k):
        row = rows[j]
        for jj in range(indptr[row], indptr[row + 1]):
            value = data[jj]
            column = inverse[:, indices[jj]]
            for u in range(n):
                response[j, u] += value * column[u]
    by_dof = np.ascontiguousarray(response.T)  # (n, k): a dof's responses side by side
    out = np.zeros((3, k, k))
    for b in range(3):
        for i in range(k):
            row = b * m + rows[i]
            target = out[b, i]
            for jj in range(indptr[row], indptr[row + 1]):
                value = data[jj]
                responses = by_dof[indices[jj]]
                for j in range(k):
                    target[j] += value * responses[j]
    return out


@njit(cache=True)
def packed_compliance(n0, n1, n2, active, speed, a0, a1, n):
    """The packed rail compliance (8n, 3n) of n points from the (3k, 3k) compliances
    ``n0``, ``n1``, ``n2`` between the ``active`` points' (k,) rows of N, ∂N/∂s and
    ∂²N/∂s² (``BridgeModel.packed_rail_compliance``): per active point i of speed v (its
    ``speed``) and force column c, u = N0, v = a₁·N0 + v·N1, a = a₀·N0 + 2·v·a₁·N1 + v²·N2
    of the y and z rows, v_x = a₁·N0 of the x row, θ = N1 of the y row (NumPy's operations
    in its order); zero rows and columns at the inactive points."""
    k = active.shape[0]
    out = np.zeros((8 * n, 3 * n))
    for p in range(k):
        v = speed[p]
        twice = 2 * v * a1
        square = v * v
        base = 8 * active[p]
        for q in range(k):
            col = 3 * active[q]
            for f in range(3):
                c = 3 * q + f
                for comp in range(2):
                    r = 3 * p + 1 + comp
                    d0, d1, d2 = n0[r, c], n1[r, c], n2[r, c]
                    out[base + comp, col + f] = d0
                    out[base + 2 + comp, col + f] = a1 * d0 + v * d1
                    out[base + 4 + comp, col + f] = a0 * d0 + twice * d1 + square * d2
                out[base + 6, col + f] = a1 * n0[3 * p, c]
                out[base + 7, col + f] = n1[3 * p + 1, c]
    return out


@njit(cache=True)
def _csr_product(indptr, indices, data, x):
    """A·x of a CSR matrix, each row summed from 0.0 in stored order (SciPy's
    ``csr_matvec``)."""
    out = np.empty(indptr.shape[0] - 1)
    for i in range(out.shape[0]):
        acc = 0.0
        for jj in range(indptr[i], indptr[i + 1]):
            acc += data[jj] * x[np.uint64(indices[jj])]  # no wraparound test (unsigned)
        out[i] = acc
    return out


@njit(cache=True)
def _step_terms(m_ptr, m_idx, m_val, c_ptr, c_idx, c_val, u, v, a, a0, a1, bh, c_acc, c_vel,
                c_rate_acc, c_update):
    """Kernel of :meth:`FullIntegrator.step_start`: pm = (a0·u + v/(βh)) + (1/(2β) − 1)·a,
    pc = (a1·u + (γ/β − 1)·v) + h/2·(γ/β − 2)·a, then (M·pm, C·pc, v/(βh), (1/(2β) − 1)·a,
    (1 − γ)·a), the scalars formed by the caller as NumPy's expressions form them."""
    n = u.shape[0]
    pm = np.empty(n)
    pc = np.empty(n)
    velocity = np.empty(n)
    acceleration = np.empty(n)
    rate = np.empty(n)
    for i in range(n):
        velocity[i] = v[i] / bh
        acceleration[i] = c_acc * a[i]
        pm[i] = (a0 * u[i] + velocity[i]) + acceleration[i]
        pc[i] = (a1 * u[i] + c_vel * v[i]) + c_rate_acc * a[i]
        rate[i] = c_update * a[i]
    return (_csr_product(m_ptr, m_idx, m_val, pm), _csr_product(c_ptr, c_idx, c_val, pc),
            velocity, acceleration, rate)


class ModalIntegrator:
    """Newmark on uncoupled modal coordinates.

    Parameters
    ----------
    omega
        Circular frequencies ω_i [rad/s], shape (m,).
    modal_damping
        c_i = 2ζ_i·ω_i [1/s], shape (m,).
    """

    def __init__(self, omega: NDArray, modal_damping: NDArray) -> None:
        self.omega = np.asarray(omega, float)
        self.modal_damping = np.asarray(modal_damping, float)

    def gain(self, h: float) -> NDArray:
        """1 / (ω² + a0 + a1·c): ∂η₁/∂(modal load), shape (m,)."""
        c = NewmarkCoefficients(h)
        return 1.0 / (self.omega**2 + c.a0 + c.a1 * self.modal_damping)

    def step(
        self, u: NDArray, v: NDArray, a: NDArray, force: NDArray, h: float
    ) -> tuple[NDArray, NDArray, NDArray]:
        """One step with the end-of-step modal load (m,); returns (η, η̇, η̈) at its end."""
        c = NewmarkCoefficients(h)
        pm, pc = c.predictors(u, v, a)
        u1 = self.gain(h) * (force + pm + self.modal_damping * pc)
        v1, a1 = c.update(u, v, a, u1)
        return u1, v1, a1

    def initial_acceleration(self, force: NDArray) -> NDArray:
        """Modal acceleration of the structure at rest under the modal load."""
        return np.asarray(force, float).copy()
