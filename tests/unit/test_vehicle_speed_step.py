"""The compiled path of ``VehicleModel.step`` against the way it composed its result before its
Python was slimmed down.

Before, ``step`` called the compiled solution (today :func:`newton_kernel.bdf2_solve`, the
same function under its former keyword interface), then did the contact-loss bookkeeping in
NumPy, built the state with the dataclass constructor and the outputs with
:func:`vehicle_fmu.outputs.wheel_outputs` and :meth:`FloorPoints.acceleration`.
``_previous_step`` below is that composition. Today one compiled call forms the state's
arrays and the outputs from the same values by the same floating-point operations in the same
order, so every output must be equal bit for bit (``assert_array_equal``, no tolerance): any
difference means the step changed, not round-off.

The cases cover what the slimmed path handles separately: rigid and Hertz contact, a change
of step size (new BDF2 coefficients and Newton base), loss of contact (a wheel with N ≤ 0:
``contact_lost_at``), repeated calls from one start state with different rail inputs (the
per-instant arguments kept between them), no rail or ground input, and a model without car
body (no floor points).
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import pickle

import numpy as np
import pytest
from vehicle_step_support import assert_same_step

from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.newton_kernel import bdf2_solve, newton_base
from vehicle_fmu.outputs import FloorPoints, wheel_outputs
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.state import VehicleState, WheelForces
from vehicle_fmu.track import Alignment

H = 2e-3
LOSS_STEPS = range(20, 24)  # steps with the rail under wheel 1 falling away at 6 g
_SOLVE_ARGS = tuple(inspect.signature(bdf2_solve.py_func).parameters)


def _line():
    bridge = BridgeParameters.paper()
    return Alignment.circular(bridge.radius, 3000.0, cant=bridge.cant).track(0.0)


def _inputs(t: float, n_wheels: int, variant: int, n: int) -> tuple[RailKinematics, np.ndarray]:
    """Rail motion reaching the wheels one by one (``variant`` shifts it, as a coupling
    iteration changes it), and a three-component ground motion; during ``LOSS_STEPS`` the rail
    under wheel 1 falls away with 60 m/s², then stays down."""
    k = np.arange(n_wheels)
    phase = np.maximum(t - 0.01 * k, 0.0) + 1e-3 * variant
    u = np.column_stack([2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase)])
    v = np.column_stack([8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase)])
    a = np.column_stack([-3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase)])
    fall = (min(n, LOSS_STEPS[-1]) - LOSS_STEPS[0] + 1) * H if n >= LOSS_STEPS[0] else 0.0
    u[0, 1] -= 30.0 * fall**2
    if n in LOSS_STEPS:
        v[0, 1] -= 60.0 * fall
        a[0, 1] -= 60.0
    acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
    return RailKinematics(u, v, a), acc * (1.0 + 0.01 * variant)


def _previous_step(model: VehicleModel, state: VehicleState, h: float,
                   rail: RailKinematics | None, ground_acc) -> tuple[VehicleState, WheelForces]:
    """``VehicleModel.step`` (compiled) as it was composed before."""
    cg = model.geometry
    rail = RailKinematics.zeros(model.n_wheels) if rail is None else rail
    acc = np.zeros(3) if ground_acc is None else np.asarray(ground_acc, dtype=float)
    t0, k = (state.t0, state.k + 1) if h == state.h_prev else (state.t, 1)
    t_new = t0 + k * h
    geo = model._geometry_at(t_new)
    if state.h_prev > 0:
        w = h / state.h_prev
        a1, a2, beta = (1 + w) ** 2 / (1 + 2 * w), -(w**2) / (1 + 2 * w), (1 + w) / (1 + 2 * w)
    else:
        a1, a2, beta = 1.0, 0.0, 1.0
    bh = float(beta * h)
    data = model._kernel_data
    contiguous = np.ascontiguousarray
    base = newton_base(contiguous(geo.stiffness0), contiguous(geo.damping0), bh,
                       data["t_rows"], data["t_cols"], data["t_vals"],
                       contiguous(model._newton_constants[0]), data["normal_scaled"])
    given = dict(
        yaw_rate=contiguous(geo.yaw_rate), force0=contiguous(geo.force0),
        ground=contiguous(geo.ground), stiffness0=contiguous(geo.stiffness0),
        damping0=contiguous(geo.damping0), xq=contiguous(geo.creep_q),
        frame_rate=contiguous(geo.loads.frame_rate), inertia=contiguous(geo.loads.inertia),
        spin_momentum=contiguous(geo.loads.spin_momentum, dtype=float), base_jac=base[0],
        base_lower=base[1], side=cg.side, conicity=cg.conicity,
        semi_spacing=cg.semi_spacing, wheel_radius=cg.wheel_radius, speed=cg.speed,
        ground_acc=contiguous(acc, dtype=float), tol=1e-10, max_iter=30,
        weight=float(model.layout.mass.sum() * model.gravity),
        factors=np.empty((model.factor_size, model.factor_size)),
        pivots=np.empty(model.factor_size, dtype=np.int64), reuse=False)
    first = ("q0", "qd0", "q_prev", "qd_prev", "x0", "normal0", "ind", "a1", "a2", "bh",
             "rail_u", "rail_v", "rail_a", "rail_vx", "rail_yaw")
    named = {name: given[name] if name in given else data[name]
             for name in _SOLVE_ARGS if name not in first}
    q, qd, qdd, normal, creep, creepage, iterations, _ = bdf2_solve(
        state.q, state.qd, state.q_prev, state.qd_prev, state.qdd[model._ind],
        state.normal_force, model._ind, a1, a2, bh, contiguous(rail.u, dtype=float),
        contiguous(rail.v, dtype=float), contiguous(rail.a, dtype=float),
        contiguous(rail.vx, dtype=float), contiguous(rail.yaw, dtype=float), **named)
    assert iterations > 0
    lost = state.contact_lost_at.copy()
    newly = (normal <= 0.0) & np.isnan(lost)
    lost[newly] = t_new
    new_state = VehicleState(t=t_new, q=q, qd=qd, qdd=qdd, normal_force=normal,
                             q_prev=state.q.copy(), qd_prev=state.qd.copy(), h_prev=float(h),
                             t0=t0, k=k, contact_lost_at=lost)
    p = model.params
    floor = FloorPoints.build(model.layout, model.speed, model.gravity, p.bogie_semi_spacing,
                              p.floor_height - p.car_cg_height)
    return new_state, wheel_outputs(cg, new_state, creep, creepage, model.static_wheel_loads,
                                    floor.acceleration(geo.frames, new_state, acc))


def _compare_history(model: VehicleModel, steps: int, iterations: int = 3) -> VehicleState:
    """Step both ways for ``steps`` instants (step size 2 ms, then 3 ms), ``iterations``
    calls per instant from one start state with different inputs; the last call's state
    goes on."""
    state = model.equilibrium_state()
    for n in range(steps):
        h = H if n < steps // 2 else 1.5 * H
        for variant in range(iterations):
            rail, acc = _inputs(state.t + h, model.n_wheels, variant, n)
            new = model.step(state, h, rail, acc)
            assert_same_step(new, _previous_step(model, state, h, rail, acc))
            _assert_values(state, *new)
        state = new[0]
    return state


def _assert_values(start: VehicleState, state: VehicleState, wheel: WheelForces) -> None:
    """States are values: the new state shares no array with its start state or with the
    outputs (the outputs' P, Q, Q/P, ΔP/P may be views of one block, as before)."""
    arrays = [a for a in state.__dict__.values() if isinstance(a, np.ndarray)]
    others = [a for a in (*start.__dict__.values(), *wheel.__dict__.values())
              if isinstance(a, np.ndarray)]
    for i, a in enumerate(arrays):
        assert not any(np.shares_memory(a, b) for b in arrays[i + 1:] + others)


@pytest.mark.parametrize("contact", ["rigid", "hertz"])
def test_compiled_step_outputs_are_bitwise_those_of_the_previous_composition(contact):
    model = VehicleModel(VehicleParameters.load("pioneer"), _line(), 33.33, 100.0,
                         contact=contact)
    state = _compare_history(model, steps=60)
    # the case is not trivial: wheel 1 lost contact while its rail fell away, the others not
    assert LOSS_STEPS[0] * H <= state.contact_lost_at[0] <= (LOSS_STEPS[-1] + 1) * H
    assert np.all(np.isnan(state.contact_lost_at[1:]))
    assert state.h_prev == 1.5 * H and state.k > 1


def test_step_without_rail_or_ground_input_is_bitwise_the_previous_one():
    model = VehicleModel(VehicleParameters.load("pioneer"), _line(), 33.33, 100.0)
    state = model.equilibrium_state()
    for _ in range(3):
        new = model.step(state, H)
        assert_same_step(new, _previous_step(model, state, H, None, None))
        state = new[0]


def test_free_wheelset_without_floor_points_is_bitwise_the_previous_step():
    """The 5-DOF wheelset has no car body: empty (0, 2) floor accelerations."""
    model = VehicleModel.free_wheelset(VehicleParameters.load("pioneer"), _line(), 30.0, 100.0)
    state = _compare_history(model, steps=10, iterations=2)
    assert state.t == pytest.approx(5 * H + 5 * 1.5 * H)


def test_value_constructors_build_what_the_dataclass_constructors_build():
    """``of_arrays`` takes every field, in the fields' order, and the objects it builds
    are ordinary frozen values: equal fields, copied and pickled like constructed ones."""
    for cls in (VehicleState, WheelForces):
        names = [f.name for f in dataclasses.fields(cls)]
        assert list(inspect.signature(cls.of_arrays).parameters) == names
    model = VehicleModel(VehicleParameters.load("pioneer"), _line(), 33.33, 100.0)
    state, wheel = model.step(model.equilibrium_state(), H)
    for value in (state, wheel):
        rebuilt = type(value)(**value.__dict__)
        for copied in (copy.deepcopy(value), pickle.loads(pickle.dumps(value))):
            assert copied.__dict__.keys() == rebuilt.__dict__.keys()
            for name, field in rebuilt.__dict__.items():
                np.testing.assert_array_equal(getattr(copied, name), field, strict=True)
        with pytest.raises(dataclasses.FrozenInstanceError):
            value.t = 0.0
