"""Accelerations on linear fixed-point maps ``H(x) = A·x + b`` with known spectral radius.

The fixed point is ``x* = (I − A)⁻¹ b``. Theory checked here: plain iteration contracts the
error by the spectral radius ρ(A) per iteration; constant relaxation by ρ((1 − ω)I + ωA);
Aitken's secant relaxation solves a map with ``A = λI`` exactly at the third iterate, whatever
``|λ|``; IQN-ILS, a least-squares (GMRES-like) model, solves an n-dimensional linear map in at
most n + 1 updates; interface Newton with the exact Jacobian in one update.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master.acceleration import (
    Aitken,
    ConstantRelaxation,
    NoAcceleration,
    make_acceleration,
)
from cosim.master.iqn import IQNILS, filtered_least_squares
from cosim.master.newton import InterfaceNewton


class LinearMap:
    """``H(x) = A x + b`` with the Jacobian available, as a coupling problem."""

    def __init__(self, A: np.ndarray, b: np.ndarray) -> None:
        self.A, self.b = A, b
        self.solution = np.linalg.solve(np.eye(len(b)) - A, b)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.A @ x + self.b

    def interface_jacobian(self) -> np.ndarray:
        return self.A


def matrix_with_spectrum(eigenvalues, seed: int = 0) -> np.ndarray:
    """A non-symmetric matrix ``S·diag(λ)·S⁻¹`` with the given real eigenvalues."""
    rng = np.random.default_rng(seed)
    n = len(eigenvalues)
    S = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    return S @ np.diag(eigenvalues) @ np.linalg.inv(S)


def errors(acceleration, problem: LinearMap, iterations: int, x0=None,
           next_step: bool = False) -> np.ndarray:
    """Error ‖x_k − x*‖ of the iterates x_0 .. x_iterations of one step (the first of a run,
    or with ``next_step`` the next one, with what the acceleration kept)."""
    n = len(problem.b)
    if not next_step:
        acceleration.initialize(n, np.ones(n), problem)
    acceleration.problem = problem
    acceleration.start_step()
    x = np.zeros(n) if x0 is None else x0
    out = [np.linalg.norm(x - problem.solution)]
    for _ in range(iterations):
        x = acceleration.update(x, problem(x))
        out.append(np.linalg.norm(x - problem.solution))
    acceleration.end_step(iterations, True)
    return np.array(out)


def test_plain_iteration_contracts_by_the_spectral_radius():
    """Asymptotic error ratio equals ρ = 0.8 (dominant eigenvalue; 1e-3 after 80 iterations)."""
    problem = LinearMap(matrix_with_spectrum([0.8, -0.5, 0.3, 0.1]), np.ones(4))
    e = errors(NoAcceleration(), problem, 80)
    assert e[-1] / e[-2] == pytest.approx(0.8, abs=1e-3)


def test_plain_iteration_diverges_beyond_spectral_radius_one():
    """ρ = 1.5: the error grows like 1.5^k."""
    problem = LinearMap(matrix_with_spectrum([-1.5, 0.5, 0.2]), np.ones(3))
    e = errors(NoAcceleration(), problem, 40)
    assert e[-1] / e[-2] == pytest.approx(1.5, abs=1e-3)


def test_constant_relaxation_rate_matches_the_relaxed_spectrum():
    """Eigenvalues −1.5 and 0.5, ω = 0.5: relaxed eigenvalues −0.25 and 0.75, so rate 0.75."""
    problem = LinearMap(matrix_with_spectrum([-1.5, 0.5]), np.array([1.0, -2.0]))
    e = errors(ConstantRelaxation(0.5), problem, 80)
    assert e[-1] / e[-2] == pytest.approx(0.75, abs=1e-3)


@pytest.mark.parametrize("lam", [-2.0, 3.0, -10.0])
def test_aitken_solves_a_scalar_multiple_of_identity_where_plain_iteration_diverges(lam):
    """A = λI, |λ| > 1: the secant ω = 1/(1 − λ) is found after two residuals (exact)."""
    problem = LinearMap(lam * np.eye(3), np.array([1.0, 2.0, -1.0]))
    e = errors(Aitken(0.5), problem, 3)
    assert e[2] < 1e-12 * e[0]


def test_aitken_converges_on_a_spread_spectrum_that_plain_iteration_cannot():
    """Eigenvalues −2 … −1.2 (ρ = 2): Aitken's dynamic ω reaches 1e-10 within 60 iterations."""
    problem = LinearMap(matrix_with_spectrum([-2.0, -1.6, -1.2]), np.ones(3))
    e = errors(Aitken(0.5), problem, 60)
    assert e[-1] < 1e-10 * e[0]


class SweptMap(LinearMap):
    """A Gauss–Seidel sweep's map: entries 0 and 1 are read from ``x`` (held), ``H(x)_0,1 =
    λ·x_0,1 + b``; entry 2 is formed from the fresh output of an earlier subsystem, ``H(x)_2 =
    5·x_0 + 1``, and never read from ``x`` (``forward``)."""

    forward = np.array([False, False, True])

    def __init__(self, lam: float) -> None:
        A = np.zeros((3, 3))
        A[0, 0] = A[1, 1] = lam
        A[2, 0] = 5.0
        super().__init__(A, np.array([1.0, 2.0, 1.0]))


@pytest.mark.parametrize("lam", [-2.0, 3.0])
def test_aitken_iterates_on_the_held_entries_of_a_gauss_seidel_sweep(lam):
    """With the sweep's fresh entry, Aitken's ω is that of the held ones (A = λI there), so
    it is exact at the third iterate as without one, and the fresh entry takes H(x)
    unrelaxed. With the fresh residual in ω (and the fresh entry relaxed as well) the
    error after three iterates is 23 % (λ = −2) and 38 % (λ = 3) of ‖x*‖."""
    problem = SweptMap(lam)
    aitken = Aitken(0.5)
    aitken.initialize(3, np.ones(3), problem)
    aitken.start_step()
    x = np.zeros(3)
    for _ in range(3):
        x_tilde = problem(x)
        x = aitken.update(x, x_tilde)
        assert x[2] == x_tilde[2]
    assert np.linalg.norm(x - problem.solution) < 1e-12 * np.linalg.norm(problem.solution)


def test_constant_relaxation_takes_a_sweeps_fresh_entries_unrelaxed():
    """x ← x + ω·r on the held entries, H(x) on the fresh one."""
    problem = SweptMap(0.5)
    relaxation = ConstantRelaxation(0.25)
    relaxation.initialize(3, np.ones(3), problem)
    x = np.array([1.0, -1.0, 7.0])
    x_tilde = problem(x)
    np.testing.assert_array_equal(relaxation.update(x, x_tilde),
                                  [1.0 + 0.25 * (x_tilde[0] - 1.0),
                                   -1.0 + 0.25 * (x_tilde[1] + 1.0), x_tilde[2]])


@pytest.mark.parametrize("n", [3, 6])
def test_iqn_ils_solves_a_linear_map_in_n_plus_one_updates(n):
    """ρ = 2.5 (plain iteration diverges); exact arithmetic gives x* after ≤ n + 1 updates."""
    spectrum = np.linspace(-2.5, 0.9, n)
    problem = LinearMap(matrix_with_spectrum(spectrum, seed=n), np.arange(1.0, n + 1))
    e = errors(IQNILS(omega_init=0.1, reuse=0), problem, n + 1)
    assert e[-1] < 1e-9 * e[0]


def test_iqn_ils_reuse_makes_the_next_step_converge_at_once():
    """After one step has spanned the space, the model is exact: next step in one update."""
    A = matrix_with_spectrum([-2.0, 0.5, 1.5, -0.7], seed=3)
    acceleration = IQNILS(omega_init=0.1, reuse=4)
    errors(acceleration, LinearMap(A, np.ones(4)), 6)
    e = errors(acceleration, LinearMap(A, np.array([3.0, -1.0, 2.0, 0.5])), 1, next_step=True)
    assert e[1] < 1e-8 * e[0]


def test_least_squares_filter_drops_a_dependent_column():
    """Third column = first + second: the filter keeps two columns, and c solves the least-
    squares problem of the kept ones (numpy's lstsq as the reference); zero rows, left out
    of the factorisation, change nothing."""
    rng = np.random.default_rng(1)
    v1, v2, r = rng.standard_normal(5), rng.standard_normal(5), rng.standard_normal(5)
    V = np.column_stack([v1, v2, v1 + v2])
    c, kept = filtered_least_squares(V, r, 1e-8)
    assert list(kept) == [0, 1]
    reference = np.linalg.lstsq(V[:, :2], -r, rcond=None)[0]
    np.testing.assert_allclose(c, reference, rtol=1e-12)
    padded = np.zeros((9, 3))
    padded[[0, 2, 3, 6, 8]] = V
    r_padded = rng.standard_normal(9)
    r_padded[[0, 2, 3, 6, 8]] = r
    c_padded, kept_padded = filtered_least_squares(padded, r_padded, 1e-8)
    assert list(kept_padded) == [0, 1]
    np.testing.assert_allclose(c_padded, reference, rtol=1e-12)


def test_newton_with_the_exact_jacobian_converges_in_one_update():
    """H linear, H' exact: x_1 = x* to round-off, with ρ(A) = 4."""
    problem = LinearMap(matrix_with_spectrum([4.0, -3.0, 0.5]), np.ones(3))
    newton = InterfaceNewton()
    e = errors(newton, problem, 1)
    assert e[1] < 1e-12 * e[0]
    assert newton.jacobian_evaluations == 1


def test_newton_reuses_its_jacobian_across_steps():
    """A second step on the same map needs no new Jacobian (it converged in one update)."""
    problem = LinearMap(matrix_with_spectrum([2.0, 0.5]), np.ones(2))
    newton = InterfaceNewton(refresh_after=3)
    errors(newton, problem, 1)
    e = errors(newton, LinearMap(problem.A, np.array([1.0, -4.0])), 1, next_step=True)
    assert e[1] < 1e-12 * e[0]
    assert newton.jacobian_evaluations == 1


@pytest.mark.parametrize("make", [lambda: IQNILS(omega_init=0.1, reuse=4), InterfaceNewton,
                                  lambda: Aitken(0.9)], ids=["iqn-ils", "newton", "aitken"])
def test_initialize_starts_an_acceleration_afresh(make):
    """A step on one map, then ``initialize`` for another of the same size: the first step
    iterates as that of a new object (bitwise the same iterates), not from the old map's
    columns, Newton factors or Aitken ω."""
    acceleration = make()
    first = LinearMap(matrix_with_spectrum([-2.0, 0.5, 1.5], seed=3), np.ones(3))
    errors(acceleration, first, 2)
    second = LinearMap(matrix_with_spectrum([0.7, -0.4, 0.2], seed=5), np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(errors(acceleration, second, 4), errors(make(), second, 4))


def test_accelerations_are_chosen_by_name_and_unknown_names_are_refused():
    """The CLI vocabulary maps to the classes; a typo is a configuration error."""
    assert isinstance(make_acceleration("iqn-ils"), IQNILS)
    assert isinstance(make_acceleration("constant", omega=0.3), ConstantRelaxation)
    with pytest.raises(ValueError, match="unknown acceleration"):
        make_acceleration("anderson")


def test_newton_refreshes_a_stale_jacobian_when_convergence_slows():
    """The first Jacobian offered is 0 (stale): the chord step is a plain iteration, slower
    than slow_rate, so Newton asks again, gets the exact one and lands on x* (ρ(A) = 0.9)."""

    class Stale(LinearMap):
        calls = 0

        def interface_jacobian(self):
            self.calls += 1
            return np.zeros_like(self.A) if self.calls == 1 else self.A

    problem = Stale(matrix_with_spectrum([0.9, 0.6]), np.ones(2))
    newton = InterfaceNewton(slow_rate=0.3)
    e = errors(newton, problem, 3)
    assert newton.jacobian_evaluations == 2
    assert e[-1] < 1e-12 * e[0]
