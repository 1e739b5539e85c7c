"""Bulk get/set of array-backed variables (one index of a buffer block, the last request
recognised by a list comparison) against pythonfmu's one-variable-at-a-time path.

The reference is ``Fmi2Slave``'s own ``get_*``/``set_*``, which call each variable's getter or
setter in turn. Both copy the same float64, int64 and bool values, so every comparison is
exact.
"""

from __future__ import annotations

import numpy as np
import pytest
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

from vehicle_fmu.array_variables import ArrayVariables, BufferBlock

_IN = {"causality": Fmi2Causality.input, "variability": Fmi2Variability.continuous}
_OUT = {"causality": Fmi2Causality.output, "variability": Fmi2Variability.continuous}
_KIND = {Real: "real", Integer: "integer", Boolean: "boolean"}


class _Slave(ArrayVariables, Fmi2Slave):
    """Buffers in a block (inputs (4, 3), outputs (5, 2), Integer and Boolean (6,)) and one
    Real input array outside it, so requests can span several arrays."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.block = BufferBlock({"real": (("inputs", (4, 3)), ("outputs", (5, 2))),
                                  "integer": (("codes", (6,)),),
                                  "boolean": (("flags", (6,)),)})
        self._bind_block(self.block)
        self.extra = np.zeros(3)
        self.gain = 2.0
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        for kind, name, attrs in ((Real, "inputs", _IN), (Real, "outputs", _OUT),
                                  (Real, "extra", _IN), (Integer, "codes", _IN),
                                  (Boolean, "flags", _IN)):
            array = self.extra if name == "extra" else self.block[name]
            for index in np.ndindex(array.shape):
                self._variable(kind, name, array, index, attrs)

    def do_step(self, current_time: float, step_size: float) -> bool:
        return True

    def _variable(self, kind, name, array, index, attrs) -> None:
        writable = attrs is _IN
        setter = (lambda v: array.__setitem__(index, v)) if writable else None
        var = kind(f"{name}{list(index)}", getter=lambda: array[index], setter=setter,
                   **attrs)
        self.register_variable(var)
        self._bind_array(_KIND[kind], var.value_reference, array, index, writable)


def _refs(slave: Fmi2Slave, kind: str, causality: str | None = None) -> list[int]:
    return [v.value_reference for v in slave.vars.values() if type(v).__name__ == kind
            and (causality is None or v.causality.name == causality)
            and v.causality.name != "parameter"]


def _buffers(slave: _Slave) -> list[np.ndarray]:
    return [slave.block.memory.copy(), slave.extra.copy()]


def _fill(slave: _Slave, rng: np.random.Generator) -> None:
    slave.block["inputs"][...] = rng.normal(size=(4, 3))
    slave.block["outputs"][...] = rng.normal(size=(5, 2))
    slave.block["codes"][...] = rng.integers(-50, 50, 6)
    slave.block["flags"][...] = rng.integers(0, 2, 6).astype(bool)
    slave.extra[...] = rng.normal(size=3)


def _request(rng: np.random.Generator, vrs: list[int]) -> list[int]:
    """A random request: a shuffled subset, with some value references repeated."""
    picked = list(rng.choice(vrs, size=int(rng.integers(1, len(vrs) + 1)), replace=False))
    picked += list(rng.choice(picked, size=int(rng.integers(0, 4))))
    return [int(vr) for vr in rng.permutation(picked)]


def test_block_buffers_are_views_of_one_memory_grouped_by_type():
    """Each buffer has its shape and dtype, the buffers of one type follow each other in
    the type's flat storage in the order given, and a write through a buffer is a write to
    the block's memory (a copy of the memory is a copy of every buffer)."""
    block = BufferBlock({"real": (("a", (2, 3)), ("b", (4,))), "integer": (("c", (3,)),),
                         "boolean": (("d", (5,)),)})
    assert block["a"].shape == (2, 3) and block["a"].dtype == np.float64
    assert block["c"].dtype == np.int64 and block["d"].dtype == np.bool_
    assert all(block[name].flags.c_contiguous for name in "abcd")
    block["a"][1, 2] = 7.5
    block["b"][0] = -1.0
    block["c"][2] = 11
    block["d"][4] = True
    np.testing.assert_array_equal(block.storage["real"], [0, 0, 0, 0, 0, 7.5, -1, 0, 0, 0])
    np.testing.assert_array_equal(block.storage["integer"], [0, 0, 11])
    saved = block.memory.copy()
    for name in "abcd":
        block[name][...] = 0
    block.memory[...] = saved
    assert block["a"][1, 2] == 7.5 and block["c"][2] == 11 and block["d"][4]
    assert all(np.shares_memory(block[name], block.memory) for name in "abcd")


@pytest.mark.parametrize("kind", ["Real", "Integer", "Boolean"])
def test_random_reads_equal_the_per_variable_reads(kind):
    """Shuffled requests with repeated value references, over inputs and outputs, inside
    and outside the block, each asked twice (the second time by the last-request path) and
    after the buffers change: the values and their Python types equal pythonfmu's."""
    slave = _Slave(instance_name="s")
    rng = np.random.default_rng(11)
    vrs = _refs(slave, kind)
    getter = f"get_{kind.lower()}"
    for _ in range(40):
        request = _request(rng, vrs)
        for _ in range(2):
            _fill(slave, rng)
            bulk = getattr(slave, getter)(list(request))
            want = getattr(Fmi2Slave, getter)(slave, list(request))
            assert bulk == want
            assert [type(v) for v in bulk] == [type(v) for v in want]


@pytest.mark.parametrize("kind", ["Real", "Integer", "Boolean"])
def test_random_writes_equal_the_per_variable_writes(kind):
    """The same random writes (repeated value references: the last value stays, reordered
    requests, several arrays) applied in bulk to one slave and through pythonfmu's setters
    to another leave every buffer bitwise the same."""
    bulk, reference = _Slave(instance_name="a"), _Slave(instance_name="b")
    rng = np.random.default_rng(12)
    vrs = _refs(bulk, kind, "input")
    assert _refs(reference, kind, "input") == vrs
    draw = {"Real": lambda n: [float(x) for x in rng.normal(size=n)],
            "Integer": lambda n: [int(x) for x in rng.integers(-9, 9, n)],
            "Boolean": lambda n: [bool(x) for x in rng.integers(0, 2, n)]}[kind]
    setter = f"set_{kind.lower()}"
    for _ in range(40):
        request = _request(rng, vrs)
        for _ in range(2):
            values = draw(len(request))
            getattr(bulk, setter)(list(request), values)
            getattr(Fmi2Slave, setter)(reference, list(request), values)
            for mine, want in zip(_buffers(bulk), _buffers(reference), strict=True):
                np.testing.assert_array_equal(mine, want)


def test_alternating_and_mutated_requests_are_not_confused():
    """A, B, A requests and a request list changed in place by the caller after its call
    are served by their own value references, not by the remembered last request."""
    slave = _Slave(instance_name="s")
    rng = np.random.default_rng(13)
    _fill(slave, rng)
    outputs, inputs = _refs(slave, "Real", "output"), _refs(slave, "Real", "input")
    for request in (outputs, inputs, outputs):
        assert slave.get_real(request) == Fmi2Slave.get_real(slave, request)
    request = list(inputs[:4])
    slave.get_real(request)
    request[0] = outputs[0]
    assert slave.get_real(request) == Fmi2Slave.get_real(slave, request)


def test_bad_requests_fail_as_pythonfmu_fails_and_leave_the_fast_path_working():
    """An unknown value reference and a variable of another type in a read raise the
    exceptions of pythonfmu's path (KeyError, TypeError); a write with an output, an
    unknown reference or a variable of another type is refused, logged at error level with
    nothing of it set (pythonfmu's own path raises TypeError there); a parameter is read by
    that path; a valid request afterwards is still served correctly."""
    slave = _Slave(instance_name="s")
    rng = np.random.default_rng(14)
    _fill(slave, rng)
    inputs, outputs = _refs(slave, "Real", "input"), _refs(slave, "Real", "output")
    unknown = max(slave.vars) + 1
    integer = _refs(slave, "Integer")[0]
    parameter = next(v.value_reference for v in slave.vars.values() if v.name == "gain")
    for bad, error in (([inputs[0], unknown], KeyError), ([inputs[0], integer], TypeError)):
        for call in (slave.get_real, lambda vrs: Fmi2Slave.get_real(slave, vrs)):
            with pytest.raises(error):
                call(bad)
    with pytest.raises(TypeError):
        Fmi2Slave.set_real(slave, [inputs[0], outputs[0]], [1.0, 2.0])
    first = slave.get_real([inputs[0]])
    for bad, reason in (([inputs[0], outputs[0]], "is an output"),
                        ([inputs[0], unknown], "no variable has value reference"),
                        ([inputs[0], integer], "is of type Integer, not Real")):
        slave.set_real(bad, [first[0] + 1.0, 2.0])
        assert reason in slave.log_queue[-1].msg
        assert slave.get_real([inputs[0]]) == first
    assert slave.get_real([parameter, inputs[1]]) == [2.0, float(slave.block["inputs"][0, 1])]
    slave.set_real(inputs, [float(k) for k in range(len(inputs))])
    assert Fmi2Slave.get_real(slave, inputs) == [float(k) for k in range(len(inputs))]
