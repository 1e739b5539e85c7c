"""The whole vehicle's moment balance in steady curving: the rails carry the roll moment of
every load at the point where it acts.

Newton's laws for the vehicle as one system, in the global frame G, about the curve centre:
the moments of gravity and of the d'Alembert forces at each body's centre of gravity (where
its coordinates put it), of the traction guides, of the gyroscopic moments −Ω × H of the
steady turn, and of the rail forces at the rails (knife edges at ±b from the track centre
line) sum to zero. Nothing inside the model enters but its state and its wheel forces: the
suspension's forces cancel in pairs, so a suspension or contact moment that is not balanced
within the vehicle shows up here. The roll component (about the car body's x_T) is the one
the wheel loads answer to. The pitch component is not balanced in this model: the
prescribed wheelset spin takes the longitudinal creep forces' moment r0·Fx (docs/vehicle.md,
Known limits).
"""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

G = 9.81
_SLOTS = ("x", "y", "z", "roll", "pitch", "yaw")


def _roll_residual(model: VehicleModel, radius: float) -> tuple[float, float]:
    """The roll moment [N·m] left over by all loads on the vehicle in its equilibrium state,
    and the vehicle's weight times b [N·m] (its scale)."""
    state = model.equilibrium_state()
    forces = model.wheel_forces(state)
    lay, names, p = model.layout, model.dof_names, model.params
    line = model.track
    kappa = 0.0 if np.isinf(radius) else 1.0 / radius
    turn = np.array([0.0, 0.0, model.speed * kappa])  # the frames' rate of turn in G
    s = model.body_arc_lengths(state.t)
    frames, origins = line.frame(s), line.position(s)
    centre = origins[0] + (line.horizontal_frame(s[:1])[0][:, 1] / kappa if kappa else 0.0)

    def coordinate(body: str, slot: str) -> float:
        key = f"{body}.{slot}"
        return float(state.q[names.index(key)]) if key in names else 0.0

    moment = np.zeros(3)
    for i, body in enumerate(lay.body_names):
        rot = frames[i]
        cg = origins[i] + rot @ np.array([coordinate(body, "x"), coordinate(body, "y"),
                                          lay.height[i] + coordinate(body, "z")])
        radial = cg - centre
        radial[2] = 0.0
        load = lay.mass[i] * (np.array([0.0, 0.0, -G]) + turn[2] ** 2 * radial)
        guide = -lay.guide_stiffness[i] * np.array([coordinate(body, x) for x in _SLOTS])
        moment += np.cross(cg - centre, load + rot @ guide[:3]) + rot @ guide[3:]
        spin = lay.spin_inertia[i] * model.speed / p.wheel_radius * rot[:, 1]
        momentum = rot @ np.diag(lay.inertia[i]) @ rot.T @ turn + spin
        moment -= np.cross(turn, momentum)
    for k, i in enumerate(np.repeat(lay.wheelsets, 2)):
        rot = frames[i]
        point = origins[i] + rot @ np.array([coordinate(lay.body_names[i], "x"),
                                             model.geometry.side[k] * p.contact_semi_spacing,
                                             0.0])
        moment += np.cross(point - centre, rot @ -forces.force[k])  # the rail on the wheel
    roll = float((frames[0].T @ moment)[0])
    return roll, float(lay.mass.sum() * G * p.contact_semi_spacing)


@pytest.mark.parametrize(("radius", "cant", "speed"), [
    (np.inf, 0.105, 20.0),  # canted straight track: the car body leans 70 mm downhill
    (750.0, 0.105, 120 / 3.6),  # the paper's curve at the paper's speed
    (750.0, 0.105, 27.85),  # its balance speed
    (750.0, 0.0, 25.0),  # no cant
])
def test_the_rails_carry_the_whole_vehicles_roll_moment(radius, cant, speed):
    """The roll moment left over is within 1e-3 of W·b (427 N·m); measured 3–207 N·m, from
    the second-order terms the linear model leaves out (a sheared spring's own force times
    its shear, the creep forces' vertical parts at the nominal contact points).

    With the normal forces at fixed arms σ(b − λr0) from the wheelset centres and the
    sheared springs' couples δ × P unbalanced, as before, 18–41 kN·m were left: the wheel
    loads missed the shift of the supported weight by the wheelsets' 27–37 mm offsets in the
    curve and by the car body's lean."""
    params = VehicleParameters.load("pioneer")
    line = Alignment.circular(radius, 3000.0, cant=cant).track(0.0)
    roll, scale = _roll_residual(VehicleModel(params, line, speed, 500.0), radius)
    assert abs(roll) < 1e-3 * scale
