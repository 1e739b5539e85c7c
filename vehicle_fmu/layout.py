"""Topology of a multibody railway vehicle: bodies, degrees of freedom, suspension elements.

Every body has six body slots (x, y, z, roll, pitch, yaw) relative to its own moving
trajectory frame; a wheelset's pitch (its spin) is prescribed, so it has five degrees of
freedom. The vehicle's 38 DOF are the car body's 6, the two bogies' 6 and the four wheelsets'
5, in that order. Suspension elements are zero-length linear spring–dampers between two
attachment points that coincide in the static state, plus rotational springs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from vehicle_fmu.parameters import VehicleParameters

__all__ = ["SLOT_NAMES", "Layout", "free_wheelset_layout", "vehicle_layout"]

SLOT_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
PITCH = 4


@dataclass(frozen=True)
class Layout:
    """Bodies and elements of one vehicle (arrays; indices are body numbers).

    Attributes
    ----------
    body_names
        Names, shape (nb,).
    offset
        Distance of each body's centre behind the vehicle's front end [m], shape (nb,).
    height
        Height of each centre of gravity above the rail-head plane [m], shape (nb,).
    mass, inertia
        [kg], shape (nb,); principal inertias [kg·m²], shape (nb, 3).
    spin_inertia
        Polar inertia of spinning bodies (wheelsets) [kg·m²], 0 for others, shape (nb,).
    wheelsets
        Body numbers of the wheelsets from the front, shape (nw,).
    dof
        Indices of the DOF in the 6·nb body slots, shape (n_dof,).
    spring_bodies
        (a, b, f) per translational element: upper body, lower body, body whose trajectory
        frame gives the element axes, shape (ne, 3).
    spring_points
        Attachment points on a and b in body coordinates [m], shape (ne, 2, 3).
    spring_stiffness, spring_damping
        Diagonal [N/m], [N·s/m] in element axes, shape (ne, 3).
    spring_preload
        Static force on body a in element axes [N], shape (ne, 3).
    rot_bodies, rot_axis, rot_stiffness
        Rotational springs: (a, b) pairs, shape (nr, 2); axis slot (3 roll, 5 yaw), shape (nr,);
        stiffness [N·m/rad], shape (nr,).
    guide_stiffness, guide_damping
        Springs and dampers from each body slot to its own trajectory frame, shape (nb, 6):
        the traction that keeps the car body at its prescribed running position s(t).
    """

    body_names: tuple[str, ...]
    offset: NDArray
    height: NDArray
    mass: NDArray
    inertia: NDArray
    spin_inertia: NDArray
    wheelsets: NDArray
    dof: NDArray
    spring_bodies: NDArray
    spring_points: NDArray
    spring_stiffness: NDArray
    spring_damping: NDArray
    spring_preload: NDArray
    rot_bodies: NDArray
    rot_axis: NDArray
    rot_stiffness: NDArray
    guide_stiffness: NDArray
    guide_damping: NDArray

    @property
    def n_bodies(self) -> int:
        return len(self.body_names)

    @property
    def n_dof(self) -> int:
        return len(self.dof)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names ``body.slot`` of the degrees of freedom, in order."""
        return tuple(f"{self.body_names[i // 6]}.{SLOT_NAMES[i % 6]}" for i in self.dof)

    def slot_of(self, body: int, slot: str) -> int:
        """Index among the DOF of one body slot (ValueError for a prescribed slot)."""
        index = self._dof_of_slot.get(6 * body + SLOT_NAMES.index(slot))
        if index is None:
            raise ValueError(f"{self.body_names[body]}.{slot} is not a degree of freedom")
        return index

    @cached_property
    def _dof_of_slot(self) -> dict[int, int]:
        """DOF index of each body slot 6·body + slot that is a degree of freedom."""
        return {int(full): i for i, full in enumerate(self.dof)}


def _dof_indices(n_bodies: int, wheelsets: list[int]) -> NDArray:
    keep = [6 * i + j for i in range(n_bodies) for j in range(6)
            if not (i in wheelsets and j == PITCH)]
    return np.array(keep, dtype=np.int64)


def vehicle_layout(p: VehicleParameters, gravity: float = 9.81) -> Layout:
    """The 38-DOF vehicle: car body, bogies 1 (front) and 2, wheelsets 1–4 from the front."""
    half = p.vehicle_length / 2
    a_b, l_w, r0 = p.bogie_semi_spacing, p.semi_wheelbase, p.wheel_radius
    names = ("car", "bogie1", "bogie2", "wheelset1", "wheelset2", "wheelset3", "wheelset4")
    offset = np.array([half, half - a_b, half + a_b,
                       half - a_b - l_w, half - a_b + l_w, half + a_b - l_w, half + a_b + l_w])
    height = np.array([p.car_cg_height, p.bogie_cg_height, p.bogie_cg_height] + [r0] * 4)
    mass = np.array([p.car_mass] + [p.bogie_mass] * 2 + [p.wheelset_mass] * 4)
    inertia = np.array(
        [[p.car_inertia_x, p.car_inertia_y, p.car_inertia_z]]
        + [[p.bogie_inertia_x, p.bogie_inertia_y, p.bogie_inertia_z]] * 2
        + [[p.wheelset_inertia_x, p.wheelset_inertia_y, p.wheelset_inertia_z]] * 4
    )
    spin = np.array([0.0, 0.0, 0.0] + [p.wheelset_inertia_y] * 4)
    bodies, points, k, c, pre = [], [], [], [], []
    w_secondary = p.car_mass * gravity / 4
    w_primary = (p.car_mass + 2 * p.bogie_mass) * gravity / 8
    k2 = [p.secondary_kx, p.secondary_ky, p.secondary_kz]
    c2 = [p.secondary_cx, p.secondary_cy, p.secondary_cz]
    k1 = [p.primary_kx, p.primary_ky, p.primary_kz]
    c1 = [p.primary_cx, p.primary_cy, p.primary_cz]
    for bogie, x_b in ((1, a_b), (2, -a_b)):
        for side in (1.0, -1.0):
            y2 = side * p.secondary_semi_spacing
            bodies.append((0, bogie, bogie))
            points.append([[x_b, y2, p.secondary_height - p.car_cg_height],
                           [0.0, y2, p.secondary_height - p.bogie_cg_height]])
            k.append(k2), c.append(c2), pre.append([0.0, 0.0, w_secondary])
        for wheelset, x_w in ((3 + 2 * (bogie - 1), l_w), (4 + 2 * (bogie - 1), -l_w)):
            for side in (1.0, -1.0):
                y1 = side * p.primary_semi_spacing
                bodies.append((bogie, wheelset, bogie))
                points.append([[x_w, y1, r0 - p.bogie_cg_height], [0.0, y1, 0.0]])
                k.append(k1), c.append(c1), pre.append([0.0, 0.0, w_primary])
    rot_bodies = np.array([[0, 1], [0, 2], [0, 1], [0, 2]], dtype=np.int64)
    rot_axis = np.array([5, 5, 3, 3], dtype=np.int64)
    rot_k = np.array([p.bogie_yaw_stiffness] * 2 + [p.anti_roll_stiffness] * 2)
    guide_k, guide_c = np.zeros((7, 6)), np.zeros((7, 6))
    guide_k[0, 0], guide_c[0, 0] = p.traction_stiffness, p.traction_damping
    return Layout(
        body_names=names,
        offset=offset,
        height=height,
        mass=mass,
        inertia=inertia,
        spin_inertia=spin,
        wheelsets=np.arange(3, 7),
        dof=_dof_indices(7, [3, 4, 5, 6]),
        spring_bodies=np.array(bodies, dtype=np.int64),
        spring_points=np.array(points, dtype=float),
        spring_stiffness=np.array(k, dtype=float),
        spring_damping=np.array(c, dtype=float),
        spring_preload=np.array(pre, dtype=float),
        rot_bodies=rot_bodies,
        rot_axis=rot_axis,
        rot_stiffness=rot_k,
        guide_stiffness=guide_k,
        guide_damping=guide_c,
    )


def free_wheelset_layout(p: VehicleParameters) -> Layout:
    """A single wheelset without suspension (5 DOF), its centre 0 m behind the front end."""
    empty3 = np.zeros((0, 3))
    return Layout(
        body_names=("wheelset1",),
        offset=np.zeros(1),
        height=np.array([p.wheel_radius]),
        mass=np.array([p.wheelset_mass]),
        inertia=np.array([[p.wheelset_inertia_x, p.wheelset_inertia_y, p.wheelset_inertia_z]]),
        spin_inertia=np.array([p.wheelset_inertia_y]),
        wheelsets=np.arange(0, 1),
        dof=_dof_indices(1, [0]),
        spring_bodies=np.zeros((0, 3), dtype=np.int64),
        spring_points=np.zeros((0, 2, 3)),
        spring_stiffness=empty3,
        spring_damping=empty3,
        spring_preload=empty3,
        rot_bodies=np.zeros((0, 2), dtype=np.int64),
        rot_axis=np.zeros(0, dtype=np.int64),
        rot_stiffness=np.zeros(0),
        guide_stiffness=np.zeros((1, 6)),
        guide_damping=np.zeros((1, 6)),
    )
