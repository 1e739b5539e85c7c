"""Wheel–rail contact geometry of conical wheels on knife-edge rails, linear in the DOF.

Wheel k belongs to wheelset w = k // 2 (0-based) and has side σ = +1 (left, even k) or −1
(right). With the wheelset's lateral y, vertical z, roll φ relative to its trajectory frame and
the rail motion (u_y, u_z) under the wheel, the rolling radius is r = r0 + σλ(y − u_y)
(conicity λ) and the vertical gap of the wheel above its rail is

    g_k = z + σ(b − λr0)φ − σλy − c_k,     c_k = u_z − σλu_y,

linear in q: g = G·q − c. Rigid contact holds g ≡ 0 and the Hertz law takes its penetration
from this linear gap. The exact gap of the rolled cone on its knife edge has, beyond these
terms, the second-order part

    g2_k = −(1 + λ²)(y − u_y)·φ − (r0 − λb + 2λ²r0)·φ²/2

(in y − u_y and φ; the yaw's λ(b − λr0)ψ²/2, a yaw stiffness of −5 kN·m/rad a wheelset, is
left out), the same for both wheels of a wheelset: a common vertical shift of < 0.1 mm at
the curving offsets, left out of the constraint, whose gradient turns the normal force with
the wheelset's offset and roll. The force N·∇(G·q + g2) has the vertical component N, the
lateral one −(σλ + (1 + λ²)φ)N and the roll moment

    [σ(b − λr0) − (1 + λ²)(y − u_y) − (r0 − λb + 2λ²r0)φ]·N

about the wheelset centre, the arm of the real contact point shifted by the wheelset's
offset from the rail (the statics of a cone on a knife edge to first order in y and φ;
``tests/unit/test_vehicle_contact_turn.py`` checks it against the exact geometry).

Creepages of the wheel relative to the rail, linearised:

    ξx = (ẋ − v_x)/v − σbψ̇/v − κ·cos φ·(σb + y) − σλ(y − u_y)/r0
    ξy = (ẏ + r0φ̇ − v_y)/v − (ψ − θ) + κ·cos φ·x
    φs = (ψ̇ + vκ·cos φ)/v − σλ/r0

(v_x the velocity of the rail's material along the track; v_y the rail's lateral velocity
following the contact, ∂u_y/∂t + v·θ, and θ = ∂u_y/∂s the rail's yaw, so that ξy holds the
rail material's velocity ∂u_y/∂t: a wheelset following a rail yawed at rest does not slip;
φs the spin about the contact normal, κ·cos φ the frame's yaw rate per metre), i.e.
ξ = X_q·q + X_v·q̇ + ξ0. The creep forces (Fx, Fy, Mz) act at (0, σb, −r0) from the
wheelset centre, Fy along the contact plane's lateral direction (0, 1, σλ)/√(1 + λ²) and
Mz about the normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.layout import Layout

__all__ = ["ContactGeometry"]


@dataclass(frozen=True)
class ContactGeometry:
    """Constant contact matrices of one vehicle (n wheels, n_dof degrees of freedom).

    Build with :meth:`build`. Attributes: ``side`` σ (n,); ``gap`` G (n, n_dof); creepage
    maps ``creep_q``/``creep_v`` (n, 3, n_dof) and the curvature-dependent part
    ``creep_q_kappa`` (n, 3, n_dof) to be multiplied by κ·cos φ of the wheel's wheelset;
    ``creep_map`` (n_dof, n, 3) from (Fx, Fy, Mz) to generalised forces; for rigid contact
    ``independent``/``dependent`` DOF indices, the map ``reduction`` T (n_dof, n_ind) and
    ``dependent_from_rail`` (n_dof, n) giving the dependent coordinates from c;
    ``wheel_y``/``wheel_roll`` (n,) the DOF of each wheel's wheelset lateral displacement
    and roll, ``tilt`` 1 + λ² and ``roll_lever`` r0 − λb + 2λ²r0 [m], the coefficients of
    the gap's second-order part (module docstring).
    """

    conicity: float
    semi_spacing: float
    wheel_radius: float
    speed: float
    side: NDArray
    wheelset_of_wheel: NDArray
    gap: NDArray
    creep_q: NDArray
    creep_v: NDArray
    creep_q_kappa: NDArray
    creep_map: NDArray
    independent: NDArray
    dependent: NDArray
    reduction: NDArray
    dependent_from_rail: NDArray
    wheel_y: NDArray
    wheel_roll: NDArray
    tilt: float
    roll_lever: float

    @classmethod
    def build(
        cls, layout: Layout, conicity: float, semi_spacing: float, wheel_radius: float,
        speed: float,
    ) -> ContactGeometry:
        lam, b, r0, v = conicity, semi_spacing, wheel_radius, speed
        beta = b - lam * r0
        nw = len(layout.wheelsets)
        n, nd = 2 * nw, layout.n_dof
        side = np.tile([1.0, -1.0], nw)
        gap = np.zeros((n, nd))
        xq = np.zeros((n, 3, nd))
        xv = np.zeros((n, 3, nd))
        xk = np.zeros((n, 3, nd))
        cmap = np.zeros((nd, n, 3))
        t_dep = np.zeros((nd, n))
        root = np.sqrt(1.0 + lam**2)
        dependent = []
        wheel_y = np.zeros(n, dtype=np.int64)
        wheel_roll = np.zeros(n, dtype=np.int64)
        for w, body in enumerate(layout.wheelsets):
            ix, iy, iz, iroll, iyaw = (layout.slot_of(body, s)
                                       for s in ("x", "y", "z", "roll", "yaw"))
            dependent += [iz, iroll]
            t_dep[iz, 2 * w] = t_dep[iz, 2 * w + 1] = 0.5
            t_dep[iroll, 2 * w], t_dep[iroll, 2 * w + 1] = 0.5 / beta, -0.5 / beta
            for k in (2 * w, 2 * w + 1):
                sg = side[k]
                wheel_y[k], wheel_roll[k] = iy, iroll
                gap[k, iz], gap[k, iroll], gap[k, iy] = 1.0, sg * beta, -sg * lam
                xv[k, 0, ix], xv[k, 0, iyaw] = 1.0 / v, -sg * b / v
                xq[k, 0, iy] = -sg * lam / r0
                xk[k, 0, iy] = -1.0
                xv[k, 1, iy], xv[k, 1, iroll] = 1.0 / v, r0 / v
                xq[k, 1, iyaw] = -1.0
                xk[k, 1, ix] = 1.0
                xv[k, 2, iyaw] = 1.0 / v
                cmap[ix, k, 0], cmap[iyaw, k, 0] = 1.0, -sg * b
                cmap[iy, k, 1], cmap[iz, k, 1] = 1.0 / root, sg * lam / root
                cmap[iroll, k, 1] = (b * lam + r0) / root
                cmap[iyaw, k, 2] = 1.0 / root
        dependent = np.array(sorted(dependent), dtype=np.int64)
        independent = np.setdiff1d(np.arange(nd), dependent)
        # rigid contact: the dependent roll follows the lateral displacement, λ·y/β
        reduction = np.zeros((nd, len(independent)))
        reduction[independent, np.arange(len(independent))] = 1.0
        col = {int(j): c for c, j in enumerate(independent)}
        for body in layout.wheelsets:
            iy, iroll = layout.slot_of(body, "y"), layout.slot_of(body, "roll")
            reduction[iroll, col[iy]] = lam / beta
        return cls(
            conicity=lam, semi_spacing=b, wheel_radius=r0, speed=v, side=side,
            wheelset_of_wheel=np.repeat(np.arange(nw), 2), gap=gap, creep_q=xq, creep_v=xv,
            creep_q_kappa=xk, creep_map=cmap, independent=independent, dependent=dependent,
            reduction=reduction, dependent_from_rail=t_dep, wheel_y=wheel_y,
            wheel_roll=wheel_roll, tilt=1.0 + lam**2,
            roll_lever=r0 - lam * b + 2 * lam**2 * r0,
        )

    @property
    def n_wheels(self) -> int:
        return len(self.side)

    def rail_offset(self, rail_u: NDArray) -> NDArray:
        """c_k = u_z − σλu_y for rail motions (n, 2) (displacement, velocity or acceleration)."""
        return rail_u[:, 1] - self.side * self.conicity * rail_u[:, 0]

    def creepage_constant(self, yaw_rate_per_m: NDArray, rail_uy: NDArray,
                          rail_vy: NDArray, rail_vx: NDArray, rail_yaw: NDArray) -> NDArray:
        """ξ0 (n, 3) for the frame yaw rates κ·cos φ [1/m] of each wheel's wheelset, the
        rail's lateral displacement u_y [m] and velocity v_y [m/s] following the contact,
        its material velocity along the track v_x [m/s] and its yaw θ [rad] under each
        wheel."""
        sg, lam, b, r0 = self.side, self.conicity, self.semi_spacing, self.wheel_radius
        out = np.empty((self.n_wheels, 3))
        out[:, 0] = -yaw_rate_per_m * sg * b + sg * lam * rail_uy / r0 - rail_vx / self.speed
        out[:, 1] = -rail_vy / self.speed + rail_yaw
        out[:, 2] = yaw_rate_per_m - sg * lam / r0
        return out

    def normal_turn(self, q: NDArray, rail_uy: NDArray) -> NDArray:
        """The gradient of the gap's second-order part, ∂g2_k/∂q on the wheelset's lateral
        displacement and roll, per wheel: shape (n, 2), columns (y, roll), for coordinates
        q (n_dof,) and the rails' lateral displacements u_y [m] (n,)."""
        phi = q[self.wheel_roll]
        offset = q[self.wheel_y] - rail_uy
        return np.column_stack([-self.tilt * phi,
                                -self.tilt * offset - self.roll_lever * phi])

    def wheel_forces(self, normal: NDArray, creep: NDArray, q: NDArray) -> NDArray:
        """Force of the rail on each wheel in T (Fx, Fy, Fz), shape (n, 3).

        ``normal`` is the vertical component N of the normal force, ``creep`` (Fx, Fy, Mz),
        ``q`` the coordinates (the wheelsets' roll φ turns the normal force's lateral
        component to −(σλ + (1 + λ²)φ)N).
        """
        lam, sg = self.conicity, self.side
        root = np.sqrt(1.0 + lam**2)
        slope = sg * lam + self.tilt * q[self.wheel_roll]  # of the turned contact plane
        return np.column_stack(
            [creep[:, 0], creep[:, 1] / root - slope * normal,
             normal + sg * lam * creep[:, 1] / root]
        )
