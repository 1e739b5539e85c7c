"""The contact geometry's gap and the normal forces' turn against the exact geometry of a
rolled cone on a knife-edge rail."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment


def _exact_gap(side: float, y: float, z: float, roll: float, u_y: float, u_z: float,
               conicity: float, semi_spacing: float, radius: float) -> float:
    """Vertical gap [m] of a wheel above its knife edge, exactly: the wheelset centre at
    (y, r0 + z) in the track plane, rolled by ``roll`` about x; the wheel's cone has the
    radius r0 − λ(ση − b) at the axle coordinate η (generatrix ζ = −(r0 + λb) + σλη below
    the axle); the knife edge at (σb + u_y, u_z). The generatrix point above the edge is
    found from y + η·cos φ − ζ·sin φ = σb + u_y."""
    lam, b, r0 = conicity, semi_spacing, radius
    c, s = np.cos(roll), np.sin(roll)
    eta = (side * b + u_y - y - (r0 + lam * b) * s) / (c - side * lam * s)
    zeta = -(r0 + lam * b) + side * lam * eta
    return r0 + z + zeta * c + eta * s - u_z


@pytest.fixture(scope="module")
def model() -> VehicleModel:
    line = Alignment.circular(np.inf, 1000.0).track(0.0)
    return VehicleModel(VehicleParameters.load("pioneer"), line, 33.33, 100.0)


def _wheel(model, k):
    cg = model.geometry
    iy, iroll = cg.wheel_y[k], cg.wheel_roll[k]
    iz = model.dof_names.index(model.dof_names[iy].replace(".y", ".z"))
    return cg, iy, iz, iroll


def test_the_gap_is_the_exact_one_to_second_order(model):
    """At the centred wheelset the exact gap's first derivatives are the linear gap's row G_k
    (∂/∂z = 1, ∂/∂φ = σ(b − λr0), ∂/∂y = −σλ, ∂/∂u_y = σλ, ∂/∂u_z = −1) and its second ones
    those of g2: ∂²/∂y∂φ = −(1 + λ²), ∂²/∂φ² = −(r0 − λb + 2λ²r0), ∂²/∂y² = 0, from central
    differences with steps of 1e-4 (their truncation error, h²/6 times the third
    derivative, about 2e-9 for the first derivatives, below 1e-7 for the second). The φ²
    coefficient r0 − λb without 2λ²r0 is 0.5 % off, 2.3e-3 m."""
    h = 1e-4
    for k in (0, 1):
        cg, iy, iz, iroll = _wheel(model, k)
        sg = cg.side[k]

        def gap(y=0.0, z=0.0, roll=0.0, u_y=0.0, u_z=0.0, sg=sg, cg=cg):
            return _exact_gap(sg, y, z, roll, u_y, u_z, cg.conicity, cg.semi_spacing,
                              cg.wheel_radius)

        first = {name: (gap(**{name: h}) - gap(**{name: -h})) / (2 * h)
                 for name in ("y", "z", "roll", "u_y", "u_z")}
        assert first["z"] == pytest.approx(cg.gap[k, iz], abs=1e-8)
        assert first["roll"] == pytest.approx(cg.gap[k, iroll], abs=1e-8)
        assert first["y"] == pytest.approx(cg.gap[k, iy], abs=1e-8)
        assert first["u_y"] == pytest.approx(sg * cg.conicity, abs=1e-8)
        assert first["u_z"] == pytest.approx(-1.0, abs=1e-8)
        cross = (gap(y=h, roll=h) - gap(y=h, roll=-h) - gap(y=-h, roll=h)
                 + gap(y=-h, roll=-h)) / (4 * h * h)
        roll2 = (gap(roll=h) - 2 * gap() + gap(roll=-h)) / h**2
        lateral2 = (gap(y=h) - 2 * gap() + gap(y=-h)) / h**2
        assert cross == pytest.approx(-cg.tilt, abs=1e-7)
        assert roll2 == pytest.approx(-cg.roll_lever, abs=1e-7)
        assert lateral2 == pytest.approx(0.0, abs=1e-7)


def test_the_normal_forces_turn_along_the_exact_gradient(model):
    """At wheelsets displaced by 2–3 mm and rolled by 1–3 mrad over rails displaced by up to
    1 mm (each wheel its own), G_k + ∂g2/∂q on (y, roll) (``normal_turn``) is the exact
    gradient of the gap to within 1e-5 (its third-order terms in offsets of up to 4e-3:
    measured 5.2e-6); without the turn it is off by (1 + λ²)(y − u_y) + (r0 − λb + 2λ²r0)φ,
    2.4e-3 and more."""
    rng = np.random.default_rng(3)
    q = np.zeros(model.n_dof)
    cg = model.geometry
    q[cg.wheel_y] = rng.uniform(2e-3, 3e-3, cg.n_wheels)
    q[cg.wheel_roll] = rng.uniform(1e-3, 3e-3, cg.n_wheels)
    rail_uy = rng.uniform(-1e-3, 1e-3, cg.n_wheels)
    turn = cg.normal_turn(q, rail_uy)
    h = 1e-6
    for k in range(cg.n_wheels):
        _, iy, _, iroll = _wheel(model, k)

        def gap(dy=0.0, droll=0.0, k=k, iy=iy, iroll=iroll):
            return _exact_gap(cg.side[k], q[iy] + dy, 0.0, q[iroll] + droll, rail_uy[k], 0.0,
                              cg.conicity, cg.semi_spacing, cg.wheel_radius)

        d_y = (gap(dy=h) - gap(dy=-h)) / (2 * h)
        d_roll = (gap(droll=h) - gap(droll=-h)) / (2 * h)
        assert cg.gap[k, iy] + turn[k, 0] == pytest.approx(d_y, abs=1e-5)
        assert cg.gap[k, iroll] + turn[k, 1] == pytest.approx(d_roll, abs=1e-5)
        assert abs(cg.gap[k, iroll] - d_roll) > 1e-3
