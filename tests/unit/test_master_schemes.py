"""Coupling schemes on mock subsystems: call order, rollback, refusals, policies, extrapolation.

The mocks are exactly integrated linear subsystems (cosim.master.mock), so the expected values
are independent closed-form computations (matrix exponentials, polynomial identities).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from cosim.errors import ConfigurationError, ConvergenceError
from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceCheck, ConvergenceMeasure
from cosim.master.coupling import CoupledSystem, gauss_seidel_order
from cosim.master.execution import Execution, step_count
from cosim.master.extrapolation import OutputHistory
from cosim.master.mock import LinearMockSubsystem
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.subsystem import Capabilities
from cosim.master.system import ConnectionSpec
from cosim.master.testing.systems import oscillator_mocks


def static_gain(name: str, gain: float, can_rollback: bool = True) -> LinearMockSubsystem:
    """y = gain·u with no state (D only): makes the coupling a fixed-point map with known slope."""
    return LinearMockSubsystem(name, [[-1.0]], [[0.0]], [[0.0]], [[gain]], [0.0], ["u"], ["y"],
                               can_get_and_set_state=can_rollback)


def gain_loop(g1: float, g2: float, offset: float = 1.0, **kw) -> CoupledSystem:
    """u1 = y2 + offset, u2 = y1: fixed point y1 = g1(g2·y1 + offset)."""
    return CoupledSystem([static_gain("a", g1, **kw), static_gain("b", g2, **kw)],
                         [ConnectionSpec("b", "y", "a", "u", offset=offset),
                          ConnectionSpec("a", "y", "b", "u")])


def test_implicit_step_saves_restores_and_releases_every_state():
    """Per macro step: one save, a restore before each re-iteration, one release, per mock;
    each save or restore is followed by set_inputs, do_step, get_outputs."""
    system = oscillator_mocks()
    scheme = make_scheme("jacobi", True, acceleration=make_acceleration("aitken"),
                         default_measure=ConvergenceMeasure("absolute", 1e-12))
    diagnostics = DiagnosticsRecorder()
    Execution(system, scheme, [diagnostics]).run(0.03, 0.01)
    assert all(sub.rollback for sub in system.subsystems)  # told before the first step
    for sub in system.subsystems:
        names = [c[0] for c in sub.calls]
        assert names.count("save_state") == 3
        assert names.count("release_state") == 3
        assert names.count("restore_state") == int(diagnostics.iterations.sum()) - 3
        for k, name in enumerate(names):
            if name in ("save_state", "restore_state"):  # an iteration follows
                assert names[k + 1:k + 4] == ["set_inputs", "do_step", "get_outputs"]


def test_implicit_scheme_refuses_subsystems_without_rollback():
    """The error names each subsystem that cannot get and set its state."""
    system = gain_loop(0.5, 0.5, can_rollback=False)
    with pytest.raises(ConfigurationError, match=r"a: cannot get and set its state") as info:
        Execution(system, make_scheme("jacobi", True)).run(1.0, 0.5)
    assert len(info.value.problems) == 2


def test_fixed_point_of_a_gain_loop_and_its_iteration_count():
    """g1 = g2 = 0.5: y1 = 0.5·(0.5·y1 + 1) → y1 = 2/3. The Jacobi iteration matrix
    [[0, g1], [g2, 0]] has eigenvalues ±0.5, so from the predictor x0 = (1, 0) (first residual
    0.5, ‖H(x*)‖ = ‖(4/3, 2/3)‖ = 1.49) the relative residual 0.5^k·0.5/1.49 falls below 1e-10
    after k = 32 updates: 33 iterations (±1 for the slowly varying denominator)."""
    system = gain_loop(0.5, 0.5)
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    scheme = make_scheme("jacobi", True, default_measure=ConvergenceMeasure("relative", 1e-10))
    Execution(system, scheme, [recorder, diagnostics]).run(1.0, 1.0)
    assert recorder.values("a.y")[-1] == pytest.approx(2.0 / 3.0, rel=1e-9)
    updates = np.ceil(np.log(1e-10 * np.hypot(4 / 3, 2 / 3) / 0.5) / np.log(0.5))
    assert abs(int(diagnostics.iterations[0]) - (updates + 1)) <= 1


def test_gauss_seidel_iteration_squares_the_jacobi_rate():
    """Serial iteration of a two-subsystem loop contracts by ρ² per iteration: fewer iterations."""
    runs = {}
    for scheme in ("jacobi", "gauss-seidel"):
        diagnostics = DiagnosticsRecorder()
        Execution(gain_loop(0.5, 0.5), make_scheme(scheme, True, default_measure=
                  ConvergenceMeasure("absolute", 1e-12)), [diagnostics]).run(1.0, 1.0)
        runs[scheme] = int(diagnostics.iterations[0])
    assert runs["gauss-seidel"] <= runs["jacobi"] // 2 + 1


@pytest.mark.parametrize(("policy", "outcome"), [("warn", "warned"), ("accept", "accepted")])
def test_non_convergence_policy_is_recorded_per_step(policy, outcome, caplog):
    """ρ = 4 without acceleration cannot converge: the outcome is recorded, 'warn' logs."""
    diagnostics = DiagnosticsRecorder()
    scheme = make_scheme("jacobi", True, max_iterations=5, policy=policy)
    with caplog.at_level(logging.WARNING):
        Execution(gain_loop(2.0, 2.0), scheme, [diagnostics]).run(2.0, 1.0)
    assert [d.outcome for d in diagnostics.steps] == [outcome, outcome]
    assert not any(d.converged for d in diagnostics.steps)
    assert ("did not converge" in caplog.text) == (policy == "warn")


def test_raise_policy_names_step_time_and_iterations():
    """ρ = 4, plain iteration, 5 iterations: the error names step 1, t = 1 s and the count."""
    with pytest.raises(ConvergenceError, match=r"step 1 \(t = 1 s\) after 5 iterations"):
        Execution(gain_loop(2.0, 2.0), make_scheme("jacobi", True, max_iterations=5)).run(
            1.0, 1.0)


def test_newton_solves_the_diverging_gain_loop_in_two_iterations():
    """ρ = 4: Newton with the exact (directional-derivative) Jacobian lands on the fixed point
    y1 = g1·offset/(1 − g1·g2) = −2/3 after one update: two iterations."""
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    scheme = make_scheme("jacobi", True, acceleration=make_acceleration("newton"),
                         default_measure=ConvergenceMeasure("absolute", 1e-12))
    Execution(gain_loop(2.0, 2.0), scheme, [recorder, diagnostics]).run(1.0, 1.0)
    assert recorder.values("a.y")[-1] == pytest.approx(-2.0 / 3.0, rel=1e-12)
    assert diagnostics.iterations[0] == 2


def test_gauss_seidel_order_follows_the_connection_graph():
    """A chain c → a → b is ordered c, a, b; a cycle is broken in declaration order."""
    chain = [ConnectionSpec("c", "y", "a", "u"), ConnectionSpec("a", "y", "b", "u")]
    assert gauss_seidel_order(["a", "b", "c"], chain) == ["c", "a", "b"]
    loop = [ConnectionSpec("a", "y", "b", "u"), ConnectionSpec("b", "y", "a", "u")]
    assert gauss_seidel_order(["a", "b"], loop) == ["a", "b"]


@pytest.mark.parametrize("acceleration", ["constant", "aitken"])
def test_relaxed_gauss_seidel_solves_a_forward_chain_in_one_sweep(acceleration):
    """A chain clock → a → b without feedback: the first sweep of a macro step gives every
    input its exact value, so the second confirms it (2 iterations a step), and b follows
    the clock exactly, 2·3·e^(−t). The relaxations leave the sweep's fresh entries
    unrelaxed; relaxed, they halve their distance to the sweep's values per iteration
    (ω = 0.5), and a step took 36–42 iterations to 1e-12 (Aitken 3)."""
    clock = LinearMockSubsystem("clock", [[-1.0]], [[0.0]], [[1.0]], [[0.0]], [1.0], ["u"],
                                ["y"])
    system = CoupledSystem([static_gain("b", 3.0), static_gain("a", 2.0), clock],
                           [ConnectionSpec("clock", "y", "a", "u"),
                            ConnectionSpec("a", "y", "b", "u")])
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    scheme = make_scheme("gauss-seidel", True, acceleration=make_acceleration(acceleration),
                         default_measure=ConvergenceMeasure("absolute", 1e-12))
    Execution(system, scheme, [recorder, diagnostics]).run(0.05, 0.01)
    assert diagnostics.iterations.tolist() == [2] * 5
    np.testing.assert_allclose(recorder.values("b.y")[1:], 6.0 * np.exp(-recorder.time[1:]),
                               rtol=1e-12)


def test_explicit_gauss_seidel_uses_fresh_outputs_of_earlier_subsystems():
    """Order a, b with static gains: b sees a's output of the same step; a the old one of b."""
    recorder = MemoryRecorder()
    Execution(gain_loop(0.5, 0.5), make_scheme("gauss-seidel", order=["a", "b"]),
              [recorder]).run(2.0, 1.0)
    # step 1: a.y = 0.5·(0 + 1) = 0.5, b.y = 0.25; step 2: a.y = 0.5·1.25, b.y = 0.3125
    assert np.allclose(recorder.values("a.y"), [0.0, 0.5, 0.625])
    assert np.allclose(recorder.values("b.y"), [0.0, 0.25, 0.3125])


@pytest.mark.parametrize("order", [0, 1, 2])
def test_extrapolation_is_exact_for_polynomials_of_its_order(order):
    """y(t) = 1 + 2t + 3t² truncated to degree ``order`` is predicted exactly one step ahead."""
    coefficients = [1.0, 2.0, 3.0][: order + 1]
    history = OutputHistory(order)
    for t in (0.0, 0.1, 0.2):
        history.push(np.array([np.polyval(coefficients[::-1], t)]))
    assert history.extrapolate()[0] == pytest.approx(np.polyval(coefficients[::-1], 0.3))


def test_convergence_measures_closed_form():
    """r = (3, 4) on scale 1 → absolute 5; relative to H(x) = (6, 8) → 0.5; residual-relative 1
    on the first call, 0.5 when the residual halves."""
    names = ["a.u", "b.u"]
    checks = {k: ConvergenceCheck([ConvergenceMeasure(k, 1.0)], names)
              for k in ("absolute", "relative", "residual-relative")}
    x, x_tilde = np.array([3.0, 4.0]), np.array([6.0, 8.0])
    assert checks["absolute"].values(x, x_tilde) == [pytest.approx(5.0)]
    assert checks["relative"].values(x, x_tilde) == [pytest.approx(0.5)]
    rr = checks["residual-relative"]
    assert rr.values(x, x_tilde) == [pytest.approx(1.0)]
    assert rr.values(x, x + 0.5 * (x_tilde - x)) == [pytest.approx(0.5)]


def test_bad_measure_settings_are_refused_together():
    """A tolerance of -1 (``cosim simulate --tol -1`` had run 50 iterations to "did not
    converge; residual 0.000e+00"), a zero scale and a negative floor: one error, each
    named."""
    with pytest.raises(ConfigurationError) as info:
        ConvergenceCheck([ConvergenceMeasure("absolute", 1e-6, "a.*", scale=0.0, floor=-1.0)],
                         ["a.u"], ConvergenceMeasure("relative", -1.0))
    assert sorted(info.value.problems) == [
        "convergence measure on '*': tolerance must be positive, got -1.0",
        "convergence measure on 'a.*': floor must not be negative",
        "convergence measure on 'a.*': scale must be positive"]


def test_a_relative_measure_with_a_floor_is_absolute_below_it():
    """H(x) = (6, 8) (norm 10) on scale 2 is 5 scaled; r = (0.3, 0.4) is 0.25 scaled. Floor 1
    (below 5): relative as without, 0.05. Floor 20: 0.25 / 20. A small quantity, H = (0.6,
    0.8) scaled 0.5, r the same: relative 0.5 without a floor, 0.25 with floor 1. A negative
    floor is a configuration error."""
    names = ["a.u", "b.u"]
    x = np.array([5.7, 7.6])
    plain = ConvergenceCheck([ConvergenceMeasure("relative", 1.0, scale=2.0)], names)
    floored = ConvergenceCheck([ConvergenceMeasure("relative", 1.0, scale=2.0, floor=1.0)], names)
    high = ConvergenceCheck([ConvergenceMeasure("relative", 1.0, scale=2.0, floor=20.0)], names)
    big = np.array([6.0, 8.0])
    assert plain.values(x, big) == floored.values(x, big) == [pytest.approx(0.05)]
    assert high.values(x, big) == [pytest.approx(0.25 / 20.0)]
    small, x_small = np.array([0.6, 0.8]), np.array([0.3, 0.4])
    assert plain.values(x_small, small) == [pytest.approx(0.5)]
    assert floored.values(x_small, small) == [pytest.approx(0.25)]
    with pytest.raises(ConfigurationError, match="floor"):
        ConvergenceCheck([ConvergenceMeasure("relative", 1.0, floor=-1.0)], names)


def test_convergence_scale_mixes_quantities():
    """A force residual of 1e3 N on a 1e4 N scale weighs as 0.1; every measure must hold."""
    check = ConvergenceCheck([ConvergenceMeasure("absolute", 0.2, "a.*", 1e4),
                              ConvergenceMeasure("absolute", 1e-3, "b.*", 1.0)], ["a.f", "b.x"])
    values = check.values(np.zeros(2), np.array([1e3, 1e-4]))
    assert values == [pytest.approx(0.1), pytest.approx(1e-4)]
    assert check.converged(values)
    assert not check.converged(check.values(np.zeros(2), np.array([1e3, 1e-2])))


def test_time_grid_is_integer_and_refuses_non_multiples():
    """1 s in steps of 0.1 s is 10 steps (despite 1/0.1 rounding); 0.3 s does not divide 1 s."""
    assert step_count(0.0, 1.0, 0.1) == 10
    with pytest.raises(ConfigurationError, match="not a multiple"):
        step_count(0.0, 1.0, 0.3)


def test_a_thousand_connections_solve_the_global_linear_system():
    """Eleven static subsystems y_i = D_i·u_i with 100 inputs each, in a ring (u_{i+1} = y_i,
    u_0 = y_10 + 1): 1100 scalar connections moved by index arrays. Implicit Jacobi with
    Newton (exact directional derivatives) lands on the solution of the global linear system
    (numpy.linalg.solve) after one update, to 1e-10 relative."""
    rng = np.random.default_rng(7)
    n, width = 11, 100
    gains = [0.3 * rng.standard_normal((width, width)) / np.sqrt(width) for _ in range(n)]
    names = [f"u{k}" for k in range(width)]
    outs = [f"y{k}" for k in range(width)]
    subs = [LinearMockSubsystem(f"s{i}", [[-1.0]], np.zeros((1, width)), np.zeros((width, 1)),
                                gains[i], [0.0], names, outs) for i in range(n)]
    connections = [ConnectionSpec(f"s{i}", f"y{k}", f"s{(i + 1) % n}", f"u{k}",
                                  offset=1.0 if i == n - 1 else 0.0)
                   for i in range(n) for k in range(width)]
    system = CoupledSystem(subs, connections)
    assert system.n_coupled == 1100
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    scheme = make_scheme("jacobi", True, acceleration=make_acceleration("newton"),
                         default_measure=ConvergenceMeasure("relative", 1e-12))
    Execution(system, scheme, [recorder, diagnostics]).run(1.0, 1.0)
    # global system on the stacked inputs U: U_{i+1} = D_i U_i, U_0 = D_10 U_10 + 1
    big = np.zeros((n * width, n * width))
    for i in range(n):
        j = (i + 1) % n
        big[j * width:(j + 1) * width, i * width:(i + 1) * width] = gains[i]
    rhs = np.zeros(n * width)
    rhs[:width] = 1.0
    inputs = np.linalg.solve(np.eye(n * width) - big, rhs)
    expected = gains[0] @ inputs[:width]
    got = np.array([recorder.values(f"s0.y{k}")[-1] for k in range(width)])
    assert np.allclose(got, expected, rtol=1e-10, atol=1e-12)
    assert diagnostics.iterations[0] == 2


def test_unknown_instances_in_a_gauss_seidel_order_are_refused():
    """A given order must name every instance and nothing else."""
    with pytest.raises(ConfigurationError, match="unknown instance 'c'"):
        Execution(gain_loop(0.5, 0.5), make_scheme("gauss-seidel", order=["a", "c"])).run(
            1.0, 1.0)


@pytest.mark.parametrize("implicit", [False, True])
def test_duplicate_instances_in_a_gauss_seidel_order_are_refused(implicit):
    """An order naming an instance twice is refused before any step, naming it; explicit
    Gauss–Seidel would otherwise step it twice per macro step."""
    system = gain_loop(0.5, 0.5)
    with pytest.raises(ConfigurationError,
                       match="instance 'a' appears 2 times in the order") as info:
        Execution(system, make_scheme("gauss-seidel", implicit,
                                      order=["a", "a", "b"])).run(1.0, 1.0)
    assert "'b'" not in str(info.value)
    assert not any(c[0] == "do_step" for sub in system.subsystems for c in sub.calls)


def test_min_iterations_are_honoured():
    """Newton solves the gain loop in two iterations; min_iterations = 4 makes it do four."""
    diagnostics = DiagnosticsRecorder()
    scheme = make_scheme("jacobi", True, acceleration=make_acceleration("newton"),
                         min_iterations=4, default_measure=ConvergenceMeasure("absolute", 1e-12))
    Execution(gain_loop(2.0, 2.0), scheme, [diagnostics]).run(2.0, 1.0)
    assert list(diagnostics.iterations) == [4, 4]
    assert all(d.outcome == "converged" for d in diagnostics.steps)


def _loop_with_a_driven_branch() -> CoupledSystem:
    """The split oscillator (left ⇄ right, re-iterated) and a branch it does not feed: a
    decaying ``clock`` (its only input unconnected) driving a static ``listener``."""
    loop = oscillator_mocks()
    clock = LinearMockSubsystem("clock", [[-1.0]], [[0.0]], [[1.0]], [[0.0]], [1.0], ["u"],
                                ["y"])
    listener = static_gain("listener", 3.0)
    return CoupledSystem([clock, listener, *loop.subsystems],
                         [ConnectionSpec("clock", "y", "listener", "u"), *loop.connections])


@pytest.mark.parametrize("acceleration", ["aitken", "newton"])
def test_subsystems_with_unchanged_inputs_step_once_per_macro_step(acceleration):
    """Gauss–Seidel from the clock: the clock's and the listener's inputs are the same in
    every iteration of a macro step, so they step once per macro step while the loop is
    re-iterated; every recorded output is bitwise that of stepping everything in every
    iteration (``skip_unchanged=False``), with Aitken and with interface Newton."""
    runs = {}
    for skip in (True, False):
        system = _loop_with_a_driven_branch()
        scheme = make_scheme("gauss-seidel", True, order=["clock", "listener", "left", "right"],
                             acceleration=make_acceleration(acceleration), skip_unchanged=skip,
                             default_measure=ConvergenceMeasure("absolute", 1e-12))
        recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
        Execution(system, scheme, [recorder, diagnostics]).run(0.05, 0.01)
        steps = {s.name: sum(c[0] == "do_step" for c in s.calls) for s in system.subsystems}
        runs[skip] = (recorder.table(), steps, int(diagnostics.iterations.sum()), scheme)
    (table, steps, iterations, scheme), (plain_table, plain_steps, plain_iterations, _) = (
        runs[True], runs[False])
    assert iterations == plain_iterations >= 5 * 2
    assert steps["clock"] == steps["listener"] == 5
    assert all(n == plain_iterations for n in plain_steps.values())
    # the loop is re-iterated; an iteration that leaves its held input bitwise as it was
    # (Aitken's last, confirming one) skips it too
    assert 5 < steps["left"] <= plain_iterations and 5 < steps["right"] <= plain_iterations
    assert scheme.skipped == sum(plain_steps.values()) - sum(steps.values())
    np.testing.assert_array_equal(table, plain_table)
    # the listener follows the clock (exact decay): 3·e^(−t) at every recorded instant
    np.testing.assert_allclose(recorder.values("listener.y")[1:],
                               3.0 * np.exp(-recorder.time[1:]), rtol=1e-12)


def test_a_subsystem_differenced_for_newton_is_stepped_again():
    """Without directional derivatives, interface Newton differentiates by perturbed steps
    with rollback; the perturbed subsystem is then stepped again in the next iteration even
    where its inputs are unchanged (the listener), and the run equals, bitwise, the one
    that steps every subsystem in every iteration."""
    tables, steps = {}, {}
    for skip in (True, False):
        system = _loop_with_a_driven_branch()
        for sub in system.subsystems:
            sub.capabilities = Capabilities(True, True, False)
        scheme = make_scheme("gauss-seidel", True, order=["clock", "listener", "left", "right"],
                             acceleration=make_acceleration("newton"), skip_unchanged=skip,
                             default_measure=ConvergenceMeasure("absolute", 1e-12))
        jacobians: list[int] = []

        def counted(differentiate=scheme.interface_jacobian, jacobians=jacobians):
            jacobians.append(1)
            return differentiate()

        scheme.interface_jacobian = counted
        recorder = MemoryRecorder()
        Execution(system, scheme, [recorder]).run(0.05, 0.01)
        tables[skip] = recorder.table()
        steps[skip] = {s.name: sum(c[0] == "do_step" for c in s.calls) for s in system.subsystems}
        if skip:
            assert jacobians
            # once per macro step, one perturbed step per Jacobian, one re-step after it
            assert steps[skip]["listener"] == 5 + 2 * len(jacobians)
    np.testing.assert_array_equal(tables[True], tables[False])
    assert steps[True]["clock"] == 5 < steps[False]["clock"]
