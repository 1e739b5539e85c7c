"""The implicit scheme's prepared bookkeeping against the formulas it replaces, bit for bit.

Each test builds the quantity both ways on the same buffers: the prepared way
(:class:`~cosim.master.coupling.SweepInputs`, :meth:`ConvergenceCheck.values`,
:meth:`CoupledSystem.coupled_inputs`) and the direct NumPy formula of the master before the
indices were prepared (``where(forward, scale·y[source] + offset, x)``, the bytes of every
input type, ``numpy.linalg.norm`` of the scaled residual). Both apply the same IEEE operations
to the same operands, so the comparison is exact (bit patterns as unsigned integers), with
NaN, infinities and signed zeros among the values.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master.convergence import ConvergenceCheck, ConvergenceMeasure
from cosim.master.coupling import CoupledSystem, SweepInputs
from cosim.master.subsystem import Capabilities, Subsystem
from cosim.master.system import ConnectionSpec
from cosim.master.variables import TYPES, Variable, VariableType

REAL, INTEGER, BOOLEAN = VariableType.REAL, VariableType.INTEGER, VariableType.BOOLEAN
SPECIAL = np.array([np.nan, -0.0, 0.0, np.inf, -np.inf, 5e-324, -1.5])


class Buffers(Subsystem):
    """A subsystem with named inputs and outputs of each type; it is never stepped."""

    capabilities = Capabilities(True, False, False)

    def __init__(self, name: str, inputs: dict, outputs: dict) -> None:
        super().__init__()
        self.name = name
        ref = iter(range(10_000))
        variables = [Variable(n, next(ref), t, "input", start=0.0 if t is REAL else 0)
                     for t, names in inputs.items() for n in names]
        variables += [Variable(n, next(ref), t, "output")
                      for t, names in outputs.items() for n in names]
        self.variables = {v.name: v for v in variables}

    def setup(self, start_time, stop_time, start_values) -> None:
        return None

    def initialize(self) -> None:
        return None

    def set_inputs(self) -> None:
        return None

    def do_step(self, t: float, h: float) -> None:
        return None

    def get_outputs(self) -> None:
        return None


def _system() -> CoupledSystem:
    """Source ``a`` (4 Real, 2 Integer, 2 Boolean outputs), a ``loop`` subsystem and ``c``.

    ``c``'s Real inputs alternate between ``a`` (earlier in the order ``a, c, loop``) and
    ``loop`` (later), so its forward inputs are not consecutive; ``loop``'s come from ``c``
    only (all forward, consecutive). Scales and offsets differ per connection, one offset is
    zero so that −0.0 · 1 + 0 turns into +0.0, one −0.0 so that it stays −0.0.
    """
    a = Buffers("a", {}, {REAL: [f"y{k}" for k in range(4)], INTEGER: ["n0", "n1"],
                          BOOLEAN: ["b0", "b1"]})
    c = Buffers("c", {REAL: [f"u{k}" for k in range(6)], INTEGER: ["n"], BOOLEAN: ["b"]},
                {REAL: ["z0", "z1", "z2"]})
    loop = Buffers("loop", {REAL: ["w0", "w1", "w2"]}, {REAL: ["q0", "q1"]})
    connections = [
        ConnectionSpec("a", "y0", "c", "u0", scale=1.0, offset=0.0),
        ConnectionSpec("loop", "q0", "c", "u1", scale=-2.5, offset=0.1),
        ConnectionSpec("a", "y1", "c", "u2", scale=3.0, offset=-7.0),
        ConnectionSpec("loop", "q1", "c", "u3", scale=0.3, offset=0.0),
        ConnectionSpec("a", "y2", "c", "u4", scale=1e300, offset=1.0),
        ConnectionSpec("a", "y3", "c", "u5", scale=-1.0, offset=0.0),
        ConnectionSpec("a", "n1", "c", "n"),
        ConnectionSpec("a", "b0", "c", "b"),
        ConnectionSpec("c", "z0", "loop", "w0", scale=2.0, offset=0.5),
        ConnectionSpec("c", "z1", "loop", "w1", scale=1.0, offset=0.0),
        ConnectionSpec("c", "z2", "loop", "w2", scale=1.0, offset=-0.0),
    ]
    return CoupledSystem([a, c, loop], connections)


def _fill(system: CoupledSystem, rng: np.random.Generator) -> np.ndarray:
    """Random outputs with the special values among them; returns an iterate ``x``."""
    y = system.outputs[REAL]
    y[:] = rng.standard_normal(len(y))
    y[rng.permutation(len(y))[:4]] = rng.choice(SPECIAL, 4)
    for t in (INTEGER, BOOLEAN):
        system.outputs[t][:] = rng.integers(-3, 4, len(system.outputs[t]))
    x = rng.standard_normal(system.n_coupled)
    x[rng.permutation(len(x))[:3]] = rng.choice(SPECIAL, 3)
    return x


def _bits(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(values).view(np.uint64)


ORDERS = {("a", "c", "loop"): [True, False, True, False, True, True, True, True, True],
          ("a", "loop", "c"): [True] * 6 + [False] * 3,
          ("loop", "c", "a"): [False, True, False, True, False, False, False, False, False]}
"""Sweep orders and the forward mask they give: interleaved, consecutive forward and held
runs (slices), and nothing forward in a block."""


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("names", list(ORDERS))
def test_sweep_inputs_equal_the_direct_gather(names, seed):
    """Per block, in the sweep order: after ``apply(x)`` the Real inputs are bitwise
    ``where(forward, scale·y[source] + offset, x)`` and the discrete inputs the outputs they
    are connected to; nothing outside the block changes."""
    rng = np.random.default_rng(seed)
    system = _system()
    order = [system.index[n] for n in names]
    forward = system.forward_mask(order)
    assert forward.tolist() == ORDERS[names]
    sweeps = [SweepInputs(system, block, forward) for block in system.blocks]
    for i in order:
        x = _fill(system, rng)
        for t in TYPES:
            system.inputs[t][:] = rng.integers(-9, 9, len(system.inputs[t]))
        before = {t: system.inputs[t].copy() for t in TYPES}
        sl = system.blocks[i].inputs[REAL]
        y = system.outputs[REAL]
        with np.errstate(over="ignore", invalid="ignore"):
            fresh = y[system.source[REAL][sl]] * system.scale[sl] + system.offset[sl]
            sweeps[i].apply(x)
        expected = before[REAL].copy()
        expected[sl] = np.where(forward[sl], fresh, x[sl])
        np.testing.assert_array_equal(_bits(system.inputs[REAL]), _bits(expected))
        for t in (INTEGER, BOOLEAN):
            expected = before[t].copy()
            dl = system.blocks[i].inputs[t]
            expected[dl] = system.outputs[t][system.source[t][dl]]
            np.testing.assert_array_equal(system.inputs[t], expected)


def test_a_negative_zero_output_reaches_a_unit_connection_as_positive_zero():
    """−0.0 · 1 + 0.0 = +0.0 and −0.0 · 1 + (−0.0) = −0.0 in IEEE arithmetic: the prepared
    gather keeps that rounding (it does not shortcut unit connections to a copy), as does
    ``coupled_inputs``; held inputs keep the iterate's −0.0."""
    system = _system()
    system.outputs[REAL][:] = -0.0
    forward = system.forward_mask([0, 1, 2])
    SweepInputs(system, system.blocks[1], forward).apply(np.full(system.n_coupled, -0.0))
    u = system.inputs[REAL][system.blocks[1].inputs[REAL]]
    # u0 = −0·1 + 0, u1, u3 held, u2 = −0·3 − 7, u4 = −0·1e300 + 1, u5 = −0·(−1) + 0
    assert np.signbit(u).tolist() == [False, True, True, True, False, False]
    # u1 = −0·(−2.5) + 0.1, u3 = −0·0.3 + 0, w0 = −0·2 + 0.5, w1 = −0·1 + 0, w2 = −0·1 − 0
    assert np.signbit(system.coupled_inputs()).tolist() == [
        False, False, True, False, False, False, False, False, True]


@pytest.mark.parametrize("seed", range(4))
def test_coupled_inputs_equal_the_direct_formula(seed):
    """``coupled_inputs`` of the current and of given outputs: bitwise scale·y[source]+offset,
    and a new array each call (the acceleration keeps the ones it is given)."""
    rng = np.random.default_rng(seed)
    system = _system()
    _fill(system, rng)
    other = rng.standard_normal(len(system.outputs[REAL]))
    for y, got in ((system.outputs[REAL], system.coupled_inputs()),
                   (other, system.coupled_inputs(other))):
        with np.errstate(over="ignore", invalid="ignore"):
            expected = y[system.source[REAL]] * system.scale + system.offset
        np.testing.assert_array_equal(_bits(got), _bits(expected))
    assert system.coupled_inputs() is not system.coupled_inputs()


def test_sweep_key_is_the_bytes_of_every_input_type():
    """The key is the Real, Integer and Boolean input bytes of the block, in that order (the
    skip test's former key), also for a block with Real inputs only and one with none."""
    system = _system()
    rng = np.random.default_rng(7)
    for t in TYPES:
        system.inputs[t][:] = rng.integers(-5, 5, len(system.inputs[t]))
    forward = system.forward_mask([0, 1, 2])
    for block in system.blocks:
        key = SweepInputs(system, block, forward).key()
        assert key == b"".join(system.inputs[t][block.inputs[t]].tobytes() for t in TYPES)


def test_sweep_key_tells_apart_exactly_what_changes_the_inputs_bitwise():
    """Equal keys exactly for bitwise equal inputs: the same NaN compares equal (a value
    comparison would not), −0.0 differs from 0.0 (a value comparison would not tell them
    apart), and a change of an Integer or Boolean input alone changes the key."""
    system = _system()
    keyed = SweepInputs(system, system.blocks[1], system.forward_mask([0, 1, 2]))
    u = system.inputs[REAL][system.blocks[1].inputs[REAL]]
    u[:] = [np.nan, 0.0, 1.0, 2.0, 3.0, 4.0]
    first = keyed.key()
    assert keyed.key() == first
    u[0] = np.nan
    assert keyed.key() == first
    u[1] = -0.0
    assert keyed.key() != first
    u[1] = 0.0
    assert keyed.key() == first
    system.inputs[INTEGER][system.blocks[1].inputs[INTEGER]] = 1
    assert keyed.key() != first
    system.inputs[INTEGER][:] = 0
    system.inputs[BOOLEAN][system.blocks[1].inputs[BOOLEAN]] = 1
    assert keyed.key() != first


def _norm_reference(check: ConvergenceCheck, x, x_tilde, first):
    """The measure values as the master computed them before: ``numpy.linalg.norm`` of the
    scaled residual, gathered per measure from the full scaled vector."""
    r = (x_tilde - x) / check.scale
    norms = [float(np.linalg.norm(r[idx])) for idx in check.indices]
    first = norms if first is None else first
    out = []
    for m, idx, norm, f in zip(check.measures, check.indices, norms, first, strict=True):
        if m.kind == "absolute":
            out.append(norm)
        elif m.kind == "relative":
            ref = float(np.linalg.norm(x_tilde[idx] / check.scale[idx]))
            out.append(norm / ref if ref > 0 else (0.0 if norm == 0 else np.inf))
        else:
            out.append(norm / f if f > 0 else 0.0)
    return out, first


def test_convergence_values_equal_numpy_norms_of_the_scaled_residuals():
    """Interleaved and consecutive selections, every kind, two measures selecting nothing
    and the unselected rest: over a macro step of five iterations each value equals
    the ``numpy.linalg.norm`` formulation exactly (the same subtraction, division, dot
    product and square root), including zero references and zero first residuals."""
    names = [f"s{k // 4}.{'uvwz'[k % 4]}" for k in range(40)]
    measures = [ConvergenceMeasure("relative", 1e-5, "*.u", 1e-3),
                ConvergenceMeasure("absolute", 1e-5, "s1?.*", 10.0),
                ConvergenceMeasure("residual-relative", 1e-3, "s[0-3].w", 0.5),
                ConvergenceMeasure("relative", 1e-5, "nothing.*", 2.0),
                ConvergenceMeasure("relative", 1e-5, "s2.v", 1.0)]
    check = ConvergenceCheck(measures, names, ConvergenceMeasure("absolute", 1e-6, scale=3.0))
    rng = np.random.default_rng(3)
    check.start_step()
    first = None
    for k in range(5):
        x = rng.standard_normal(40) * 10.0 ** rng.integers(-6, 6, 40)
        x_tilde = x + rng.standard_normal(40) * 10.0 ** -k
        if k == 1:
            x_tilde[8:12] = 0.0  # s2: zero reference of "s2.v"
        if k == 3:
            x_tilde = x.copy()  # converged exactly: zero norms
        expected, first = _norm_reference(check, x, x_tilde, first)
        assert check.values(x, x_tilde) == expected
    check.start_step()
    x = np.zeros(40)
    expected, _ = _norm_reference(check, x, x, None)  # zero first residual
    assert check.values(x, x) == expected == [0.0] * len(check.measures)
