"""The per-instant arguments of the compiled vehicle step on a uniform track.

On a tangent or a circular arc, :meth:`VehicleModel._instant_args` forms only the arguments
that depend on the bodies' azimuth (the ground-acceleration coupling −m·Rᵀ and the car body's
rotation) and takes the others from the first instant with the same curvature, cant and β·h
(``_uniform_instant``). The reference is the general path, which builds everything from the
geometry of the instant (:meth:`VehicleModel._geometry_at`, :func:`newton_kernel.newton_base`).
The claim is exact equality, not closeness: in a uniform stretch the segment's curvature and
cant are constants, so the frame-fixed loads are formed from the same numbers by the same
operations; any difference would mean a term depends on the position after all. Hence
``assert_array_equal`` throughout, on every argument and on whole runs.

Cases: the paper line (one circular arc through the bridge), a line with tangents and
transition curves (where the path must fall back to the general one, and where the same
curvature comes back on a later arc), a straight line, and a step-size change (a new β·h).
"""

from __future__ import annotations

import numpy as np
import pytest
from vehicle_step_support import transition_line as _transition_line

from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.inertia import FrameLoads, ground_on_dof
from vehicle_fmu.model import _INSTANT_ORDER, VehicleModel, _bdf2_coefficients
from vehicle_fmu.newton_kernel import INSTANT_ARGS
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment, Tangent

H = 5e-3
SPEED = 33.33


def _paper_line():
    bridge = BridgeParameters.paper()
    return Alignment.circular_through(bridge.radius, 1000.0, 0.4, 100.0,
                                      cant=bridge.cant).track(0.75)


def _straight_line():
    return Alignment([Tangent(600.0)], azimuth0=1.1).track(0.0)


def _model(line, s_front0=30.0):
    return VehicleModel(VehicleParameters.load("pioneer"), line, SPEED, s_front0)


def _general(model: VehicleModel, t: float, h: float, h_prev: float) -> tuple:
    """The instant's arguments built from its geometry (the path before the uniform one)."""
    bh = float(_bdf2_coefficients(h, h_prev)[2])
    return _INSTANT_ORDER(model._instant_named(model._geometry_at(t), bh))


@pytest.mark.parametrize("line", [_paper_line, _transition_line, _straight_line])
def test_uniform_instants_equal_the_general_path(line):
    """Every argument, at 400 instants over 13 s (the transition line: tangents, clothoids
    and arcs in turn), equals the one built from the instant's geometry."""
    model, reference = _model(line()), _model(line())
    uniform = 0
    for n in range(1, 401):
        t = n * 0.033
        h_prev = H if n % 97 else 0.5 * H  # β·h changes now and then
        fast = model._instant_args(t, H, h_prev)[3]
        uniform += model._uniform_instant(t, model._instant_args(t, H, h_prev)[2]) is not None
        for name, got, want in zip(INSTANT_ARGS, fast, _general(reference, t, H, h_prev),
                                   strict=True):
            np.testing.assert_array_equal(got, want, err_msg=f"{name} at t = {t}")
    assert uniform > 100  # the uniform path was taken, not only the general one
    if line is _transition_line:
        assert uniform < 400  # and the transitions fell back to the general path


def test_transitions_fall_back_to_the_general_path():
    """Bodies on a clothoid (curvature varying under them) get no uniform arguments; bodies
    well inside the arc and on the tangent do."""
    model = _model(_transition_line(), s_front0=0.0)
    bh = float(model._instant_args(1.0, H, H)[2])

    def front_at(s):  # time at which the leading body reaches line arc length s
        return (s - model.s_front0 + model.layout.offset.min()) / SPEED

    assert float(np.ptp(model.layout.offset)) < 25.0  # the vehicle fits on the 60 m arc
    assert model._uniform_instant(front_at(65.0), bh) is None  # front on the first clothoid
    assert model._uniform_instant(front_at(91.0), bh) is None  # rear still on it
    assert model._uniform_instant(front_at(148.0), bh) is not None  # all on the arc
    assert model._uniform_instant(front_at(39.0), bh) is not None  # all on the tangent


def test_ground_on_dof_equals_the_frame_loads():
    """The ground coupling alone equals the ``ground`` of ``FrameLoads.on_dof``."""
    model = _model(_transition_line())
    for t in np.linspace(0.0, 8.0, 41):
        geo = model._geometry_at(float(t))
        rotation = model.track.points(model.body_arc_lengths(float(t))).frame
        got = ground_on_dof(np.asarray(model.layout.dof, dtype=np.int64), model.layout.mass,
                            rotation)
        np.testing.assert_array_equal(got, geo.ground)
        loads = FrameLoads.build(model.layout, geo.frames, model.speed, model.spin_rate,
                                 model.gravity)
        np.testing.assert_array_equal(got, loads.on_dof(model.layout.dof,
                                                        *_zero_affine(model))[1])


def _zero_affine(model):
    n = model.n_dof
    return np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)


@pytest.mark.parametrize("line", [_paper_line, _transition_line])
def test_runs_equal_with_and_without_the_uniform_path(line, monkeypatch):
    """300 coupled-style steps (two calls per instant with different rail inputs, a ground
    motion, a step-size change) give the same states and outputs bit for bit."""
    def run(model):
        state, out = model.equilibrium_state(), []
        k = np.arange(model.n_wheels)
        for n in range(300):
            h = H if n < 150 else 0.5 * H
            t = state.t + h
            acc = np.array([0.8 * np.sin(9 * t), 0.6 * np.cos(7 * t), 0.3 * np.sin(5 * t)])
            for variant in (0, 1):
                phase = t - 0.01 * k + 1e-3 * variant
                rail = RailKinematics(
                    np.column_stack([2e-5 * np.sin(40 * phase), -2e-4 * np.sin(30 * phase)]),
                    np.column_stack([8e-4 * np.cos(40 * phase), -6e-3 * np.cos(30 * phase)]),
                    np.column_stack([-3.2e-2 * np.sin(40 * phase), 0.18 * np.sin(30 * phase)]))
                new, wheel = model.step(state, h, rail, acc)
                out.append((new.q, new.qd, new.qdd, new.normal_force, wheel.force,
                            wheel.floor_acceleration))
            state = new
        return out

    fast = run(_model(line()))
    general = _model(line())
    monkeypatch.setattr(general, "_uniform_instant", lambda t, bh: None)
    for got, want in zip(fast, run(general), strict=True):
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)


def test_uniform_frames_is_uniform_around_and_frames_in_one():
    """``TrackLine.uniform_frames`` is ``None`` exactly where ``uniform_around`` fails, and
    elsewhere the frames of ``points`` (bit for bit) with the first point's curvature and
    cant."""
    line = _transition_line()
    rng = np.random.default_rng(4)
    seen = set()
    for start in rng.uniform(-10.0, 360.0, 300):
        s = start + np.array([0.0, 2.5, 17.5, 20.0, 10.0])
        found = line.uniform_frames(s, 0.05)
        uniform = line.uniform_around(s, 0.05)
        seen.add(uniform)
        assert (found is not None) == uniform
        if uniform:
            points = line.points(s)
            np.testing.assert_array_equal(found[0], points.frame)
            assert (found[1], found[2]) == (points.curvature[0], points.cant[0])
    assert seen == {True, False}
