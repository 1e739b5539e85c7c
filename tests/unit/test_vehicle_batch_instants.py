"""The instants' arguments of a batch of vehicles on one track line, formed in one compiled
call (``vehicle_fmu.batch._UniformTrack``, ``vehicle_fmu.instant_kernel``), against each
vehicle's own ``VehicleModel._instant_args``.

The claim is equality bit for bit (``assert_array_equal``, dtype and shape too): on uniform
track the kernel forms the two azimuth-dependent arguments from the same numbers by the
same operations as each vehicle's own call, and the others are that vehicle's own kept
arrays; off uniform track the vehicle's own call is used. The typed list the compiled steps
take is kept from one instant to the next with those two arrays written in place, so the
test walks a train over tangents, clothoids and arcs, with step-size changes, and checks
the list's every entry at every instant against a twin train's own arguments, and that the
list was both kept and made anew on the way. Whole batched steps on that line are checked
against each vehicle's own steps.
"""

from __future__ import annotations

import numpy as np
import pytest
from vehicle_step_support import SPEED, assert_same_step, fleet_rails, own_step
from vehicle_step_support import transition_line as _transition_line

from vehicle_fmu.batch import VehicleBatch, _UniformTrack
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.newton_kernel import INSTANT_ARGS
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.state import VehicleState
from vehicle_fmu.track import Alignment, Arc, Clothoid, Tangent

H = 5e-3


def _arc_line():
    return Alignment.circular(750.0, 3000.0, cant=0.105).track(0.75)


def _train(line, fronts=(60.0, 35.0, 10.0), contact=("rigid", "rigid", "hertz")):
    params = VehicleParameters.load("pioneer")
    return [VehicleModel(params, line, SPEED, s, contact=c)
            for s, c in zip(fronts, contact, strict=True)]


@pytest.mark.parametrize("line", ["transitions", "arc"])
def test_the_kept_list_holds_each_vehicles_own_arguments_at_every_instant(line):
    """300 instants of 20 ms (6 s, the train's front from 60 m to 260 m), β·h changing now
    and then: on the line of tangents, clothoids and arcs (each vehicle in turn on uniform
    and non-uniform track, the list made anew), and on one circular arc (the list kept
    but when β·h changes)."""
    line = _transition_line() if line == "transitions" else _arc_line()
    train, twins = _train(line), _train(line)
    track = _UniformTrack.of(train)
    assert track is not None
    previous, kept, made, uniform_seen, general_seen = None, 0, 0, 0, 0
    for n in range(1, 301):
        t = n * 0.02
        h = H if n % 53 else 0.5 * H
        h_prev = [H if (n + m) % 41 else 0.5 * H for m in range(3)]
        a1, a2, bh, instants = track.instants(train, np.full(3, t), h, h_prev)
        kept, made = kept + (instants is previous), made + (instants is not previous)
        previous = instants
        for m, twin in enumerate(twins):
            want = twin._instant_args(t, h, h_prev[m])
            assert (a1[m], a2[m], bh[m]) == want[:3]
            for name, got, expected in zip(INSTANT_ARGS, instants[m], want[3], strict=True):
                got = np.asarray(got)
                assert got.dtype == np.asarray(expected).dtype, name
                np.testing.assert_array_equal(got, expected, strict=True,
                                              err_msg=f"{name}, vehicle {m}, t = {t}")
            found = twin._uniform_instant(t, want[2]) is not None
            uniform_seen += found
            general_seen += not found
    if general_seen == 0:  # the arc
        assert general_seen == 0 and kept > 200
    else:
        assert uniform_seen > 200 and general_seen > 200 and made > 100


def test_a_call_on_another_stretch_makes_its_instants_anew():
    """Calls on one uniform stretch after the other keep the list (nothing to make: the
    kernel rewrites the two arrays that move on), but a call whose vehicles are all on
    uniform track of another curvature and cant, with no call in between, makes each
    vehicle's tuple anew: at every call the arguments are each vehicle's own, also when the
    calls jump from a tangent to an arc and back."""
    r = 1.0 / 750.0
    line = Alignment([Tangent(400.0), Clothoid(50.0, 0.0, r, 0.0, 0.105),
                      Arc(400.0, r, 0.105)]).track(0.75)
    train, twins = _train(line), _train(line)
    track = _UniformTrack.of(train)
    h_prev = [H, H, H]
    times = (2.0, 2.02, 2.04, 14.0, 14.02, 2.06, 2.08)  # front at 127 m, then at 527 m
    previous, kept = None, 0
    for t in times:
        a1, a2, bh, instants = track.instants(train, np.full(3, t), H, h_prev)
        kept += instants is previous
        previous = instants
        for m, twin in enumerate(twins):
            want = twin._instant_args(t, H, H)
            assert twin._uniform_instant(t, want[2]) is not None  # all on uniform track
            assert (a1[m], a2[m], bh[m]) == want[:3]
            for name, got, expected in zip(INSTANT_ARGS, instants[m], want[3], strict=True):
                np.testing.assert_array_equal(np.asarray(got), expected, strict=True,
                                              err_msg=f"{name}, vehicle {m}, t = {t}")
    assert kept == 4  # kept on each stretch, made at the jumps


def test_batched_steps_over_transitions_are_each_vehicles_own_steps():
    """120 steps (5 ms, then 2.5 ms) of three vehicles on the first clothoid and coming
    onto the arc (the instants from the kernel, from each vehicle's own call, the list made
    anew in between), each state and wheel force that of the vehicle's own step bit for
    bit."""
    line = _transition_line()
    train = _train(line, fronts=(104.0, 79.0, 54.0))
    batch = VehicleBatch.of(train)
    assert batch._track is not None
    states = tuple(v.equilibrium_state() for v in train)
    uniform = 0
    for n in range(120):
        h = H if n < 80 else 0.5 * H
        t = states[0].t + h
        acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
        rails = fleet_rails(t, 0, n % 2)
        step = batch.step(states, h, rails, acc)
        for m, model in enumerate(train):
            assert_same_step((step.state(m), step.wheel_forces(m)),
                             own_step(model, states[m], h, rails, m, acc))
        states = tuple(step.state(m) for m in range(3))
        uniform += train[0]._uniform_instant(t, float(step._start.bh[0])) is not None
    assert 0 < uniform < 120  # the front vehicle came onto the arc on the way


def test_vehicles_on_different_lines_form_their_own_instants():
    """Vehicles on two track line objects (or a line of another class) are batched but
    form their instants one by one."""
    a, b = _transition_line(), _transition_line()
    params = VehicleParameters.load("pioneer")
    mixed = [VehicleModel(params, a, SPEED, 60.0), VehicleModel(params, b, SPEED, 30.0)]
    batch = VehicleBatch.of(mixed)
    assert batch is not None and batch._track is None
    states = tuple(v.equilibrium_state() for v in mixed)
    rails = np.zeros((16, 8))
    step = batch.step(states, H, rails, np.zeros(3))
    for m, model in enumerate(mixed):
        assert_same_step((step.state(m), step.wheel_forces(m)),
                         own_step(model, states[m], H, rails, m, np.zeros(3)))

    class OtherLine(type(a)):
        pass

    other = _transition_line()
    other.__class__ = OtherLine
    assert _UniformTrack.of([VehicleModel(params, other, SPEED, 60.0)]) is None


def test_vehicles_of_one_kind_share_their_constant_and_instant_arrays():
    """Equal arrays are passed as one object (each vehicle's values still its own, the
    tests above); arrays that differ (a Hertz vehicle's contact constants, the ground
    coupling of each instant) are each vehicle's own."""
    line = _arc_line()
    train = _train(line)  # rigid, rigid, Hertz
    batch = VehicleBatch.of(train)
    constants = [batch._constants[m] for m in range(3)]
    for a, b in zip(constants[0], constants[1], strict=True):
        if isinstance(a, np.ndarray):
            assert a is b  # the two rigid vehicles: every array one object
    assert any(isinstance(a, np.ndarray) and a is not c and not np.array_equal(a, c)
               for a, c in zip(constants[0], constants[2], strict=True))
    states = tuple(v.equilibrium_state() for v in train)
    batch.step(states, H, np.zeros((24, 8)), np.zeros(3))
    instants = [batch._start.instants[m] for m in range(3)]
    ground = INSTANT_ARGS.index("ground")
    for name, a, b in zip(INSTANT_ARGS, instants[0], instants[1], strict=True):
        if name in ("ground", "car_rotation"):
            assert a is not b
        elif np.array_equal(a, b):
            assert a is b, name
    assert not np.shares_memory(instants[0][ground], instants[1][ground])


def test_a_start_that_fails_leaves_no_start_to_reuse():
    """The instants' arrays are rewritten when a new start is formed: if forming it fails
    (a state of the wrong length), stepping the earlier states again must not reuse the
    earlier start with the failed instant's values in its arrays."""
    line = _arc_line()
    train = _train(line, contact=("rigid", "rigid", "rigid"))
    batch = VehicleBatch.of(train)
    s0 = tuple(v.equilibrium_state() for v in train)
    acc = np.array([3.0, 2.0, 0.5])
    first = batch.step(s0, H, np.zeros((24, 8)), acc).forces.copy()
    later = tuple(VehicleState(**{**vars(s), "t": 0.2, "t0": 0.2}) for s in s0)
    batch.step(later, H, np.zeros((24, 8)), acc)
    assert np.array_equal(batch.step(s0, H, np.zeros((24, 8)), acc).forces, first)
    short = list(later)
    short[2] = VehicleState(**{**vars(later[2]), "q": later[2].q[:-1]})
    with pytest.raises(ValueError):
        batch.step(tuple(short), H, np.zeros((24, 8)), acc)
    np.testing.assert_array_equal(batch.step(s0, H, np.zeros((24, 8)), acc).forces, first,
                                  strict=True)
