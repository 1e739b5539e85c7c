"""Discrete inputs set only when they differ from what the FMU instance holds
(:class:`cosim.master.held_inputs.HeldInputs`, the hot path of
:class:`cosim.master.fmu.FmuSubsystem`).

The instance under test is the C mass–spring test FMU, whose Integer and Boolean inputs
(``tag_in``, ``flag_in``) are part of its FMU state and come back as outputs (``tag_out``,
``flag_out``): a set call wrongly left out shows as an output that is not the input. The set
calls are counted by wrapping the library functions the hot path calls.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

from cosim.master.coupling import CoupledSystem
from cosim.master.fmu import FmiCallError, FmuSubsystem
from cosim.master.held_inputs import HeldInputs
from cosim.master.system import ConnectionSpec
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.variables import VariableType

REAL, INTEGER, BOOLEAN = VariableType.REAL, VariableType.INTEGER, VariableType.BOOLEAN


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def _counted(fmu, fail_once: str | None = None):
    """Instance ``b`` fed Real, Integer and Boolean inputs, its set calls counted (``calls``)
    and, with ``fail_once``, that call returning fmi2Warning the first time."""
    a, b = FmuSubsystem(fmu, "a"), FmuSubsystem(fmu, "b")
    connections = [ConnectionSpec("a", "x", "b", "u"),
                   ConnectionSpec("a", "counter", "b", "tag_in"),
                   ConnectionSpec("a", "x_positive", "b", "flag_in")]
    system = CoupledSystem([a, b], connections, {"b": {"k_wall": 3.0}})
    b.setup(0.0, None, system.start_values["b"])
    b.initialize()
    calls = collections.Counter()
    unconverted = b._unconverted_call

    def counting(transfer, call):
        function, arguments, name = unconverted(transfer, call)

        def counted(*args):
            if name.startswith("fmi2Set"):
                calls[name] += 1
            if name == fail_once and calls[name] == 1:
                return 1  # fmi2Warning: raised, the instance not failed
            return function(*args)
        return counted, arguments, name

    b._unconverted_call = counting
    b.expect_rollback(True)  # the hot path rebuilt with the counted calls
    return b, calls


def _set(b, tag: int, flag: bool, u: float) -> None:
    b.inputs.values[INTEGER][b.inputs.names[INTEGER].index("tag_in")] = tag
    b.inputs.values[BOOLEAN][b.inputs.names[BOOLEAN].index("flag_in")] = int(flag)
    b.inputs.values[REAL][b.inputs.names[REAL].index("u")] = u


def _echo(b) -> tuple[int, int]:
    out = b.outputs
    return (int(out.values[INTEGER][out.names[INTEGER].index("tag_out")]),
            int(out.values[BOOLEAN][out.names[BOOLEAN].index("flag_out")]))


def test_unchanged_discrete_inputs_are_set_once(fmu):
    """Five steps with new Real inputs and the same Integer and Boolean ones: fmi2SetReal at
    every step, fmi2SetInteger and fmi2SetBoolean once; a changed Integer is set again."""
    b, calls = _counted(fmu)
    t, h = 0.0, 0.05
    for k in range(5):
        _set(b, 7, True, 0.1 * k)
        b.advance(t, h)
        t += h
        assert _echo(b) == (7, 1)
    assert calls == {"fmi2SetReal": 5, "fmi2SetInteger": 1, "fmi2SetBoolean": 1}
    _set(b, 8, True, 0.0)
    b.advance(t, h)
    assert _echo(b) == (8, 1)
    assert calls == {"fmi2SetReal": 6, "fmi2SetInteger": 2, "fmi2SetBoolean": 1}
    b.terminate()


def test_a_state_restored_with_other_values_has_them_set_again(fmu):
    """Saved with tag 1, stepped with tag 2, restored: the instance holds tag 1 again, so
    tag 2 is set again (and tag 1 too, after another restore); restored to a state saved
    with the values the master has, nothing is set."""
    b, calls = _counted(fmu)
    h = 0.05
    _set(b, 1, False, 0.0)
    b.advance(0.0, h)
    index = b.save_state()
    _set(b, 2, False, 0.0)
    b.advance(h, h)
    assert _echo(b) == (2, 0) and calls["fmi2SetInteger"] == 2
    b.restore_state(index)
    b.advance(h, h)  # tag 2 again: the restored instance held 1
    assert _echo(b) == (2, 0) and calls["fmi2SetInteger"] == 3
    b.restore_state(index)
    _set(b, 1, False, 0.0)
    b.advance(h, h)  # the state's own tag: unknown after the restore, so set
    assert _echo(b) == (1, 0) and calls["fmi2SetInteger"] == 4
    b.restore_state(index)
    b.advance(h, h)  # saved with tag 1, last set 1: held either way
    assert _echo(b) == (1, 0) and calls["fmi2SetInteger"] == 4
    assert calls["fmi2SetBoolean"] == 1
    b.release_state(index)
    b.terminate()


def test_a_set_call_that_failed_is_made_again(fmu):
    """fmi2SetInteger returning fmi2Warning raises; the next step sets the Integer inputs
    again (their values unknown), and the instance echoes them."""
    b, calls = _counted(fmu, fail_once="fmi2SetInteger")
    _set(b, 5, True, 0.0)
    with pytest.raises(FmiCallError, match="fmi2SetInteger"):
        b.advance(0.0, 0.05)
    b.advance(0.0, 0.05)
    assert calls["fmi2SetInteger"] == 2
    assert _echo(b) == (5, 1)
    b.terminate()


def test_held_values_follow_saves_and_restores():
    """The bookkeeping alone: unknown at first; held after a set; a restore keeps a transfer's
    values only where the state was saved with the same; unknown after forget and for a
    state it never saw."""
    held = HeldInputs(2)
    a, b = np.array([1, 2], dtype=np.int32), np.array([3], dtype=np.int32)
    assert not held.unchanged(0, a) and not held.unchanged(1, b)
    held.sent(0, a)
    held.sent(1, b)
    assert held.unchanged(0, a) and held.unchanged(1, b)
    held.saved(10)
    held.sent(1, np.array([4], dtype=np.int32))
    held.restored(10)
    assert held.unchanged(0, a)
    assert not held.unchanged(1, b) and not held.unchanged(1, np.array([4], dtype=np.int32))
    held.released(10)
    held.restored(10)  # released: nothing known of it
    assert not held.unchanged(0, a)
    held.sent(0, a)
    held.forget()
    assert not held.unchanged(0, a)
    nan = np.array([np.nan])
    held.sent(0, nan)
    assert held.unchanged(0, nan.copy())  # compared as bytes
