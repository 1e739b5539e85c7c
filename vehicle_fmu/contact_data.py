"""Data exchanged at the wheel–rail interface, shared by the bridge and vehicle physics.

Components are in the canted track frame T of the contact point's track (docs/interface.md):
x_T along the track, y_T in the track plane to the left, z_T normal to it, up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ContactPoints", "RailKinematics"]

#: the fields of :class:`ContactPoints` and the dtype each is converted to
_FIELD_DTYPES = (("track", np.dtype(np.int64)), ("s", np.dtype(np.float64)),
                 ("v", np.dtype(np.float64)), ("y", np.dtype(np.float64)),
                 ("active", np.dtype(bool)))


@dataclass(frozen=True)
class ContactPoints:
    """Positions of n wheel–rail contact points.

    Attributes
    ----------
    track
        Track index j of each point, 1-based integers, shape (n,).
    s
        Arc length along that track [m], shape (n,).
    v
        ds/dt of each point [m/s], shape (n,).
    y
        Lateral position of the contact point in T from the track centre line [m], shape (n,)
        (+b for a left rail, −b for a right rail with knife-edge rails).
    active
        Whether the point transmits load (inactive points carry no force), shape (n,).
    """

    track: NDArray
    s: NDArray
    v: NDArray
    y: NDArray
    active: NDArray

    def __post_init__(self) -> None:
        s = self.s
        n = s.shape[0] if type(s) is np.ndarray and s.ndim == 1 else len(np.atleast_1d(s))
        for name, dtype in _FIELD_DTYPES:
            value = getattr(self, name)
            # an array that already is what the conversion would give is kept as it is
            if not (type(value) is np.ndarray and value.dtype == dtype and value.shape == (n,)):
                object.__setattr__(self, name, np.asarray(value, dtype=dtype).reshape(n))

    @classmethod
    def trusted(cls, track: NDArray, s: NDArray, v: NDArray, y: NDArray,
                active: NDArray) -> ContactPoints:
        """Contact points from arrays that are already what the constructor makes of its
        arguments: numpy arrays of shape (n,), int64 ``track``, float64 ``s``, ``v``, ``y``,
        bool ``active``. Nothing is checked or converted (the fields are the arrays given):
        for callers that build these arrays themselves; everyone else uses the constructor.
        """
        points = object.__new__(cls)
        fields = points.__dict__
        fields["track"], fields["s"], fields["v"], fields["y"] = track, s, v, y
        fields["active"] = active
        return points

    def __len__(self) -> int:
        return len(self.s)


@dataclass(frozen=True)
class RailKinematics:
    """Motion of the rail head at n contact points, components (y_T, z_T), with the rail
    material's velocity along the track and the rail's yaw.

    Attributes
    ----------
    u
        Displacement from the undeformed position [m], shape (n, 2).
    v
        Total time derivative of ``u`` following the moving contact point [m/s], shape (n, 2).
    a
        Second total time derivative of ``u`` following the point [m/s²], shape (n, 2).
    vx
        Velocity along x_T of the rail-head material point at the contact point [m/s], shape
        (n,): ∂u_x/∂t, without the convective term ṡ·∂u_x/∂s (the rail's axial strain times
        ṡ), since the longitudinal creepage is the slip of the wheel over the rail's material.
        Zeros when not given (a rail at rest along the track).
    yaw
        Yaw of the rail head at the contact point [rad], shape (n,): ∂u_y/∂s, the rotation
        about z_T of the deflected rail (positive turning left). The creepages need the
        rail material's lateral velocity ∂u_y/∂t = v_y − ṡ·yaw. Zeros when not given.
    """

    u: NDArray
    v: NDArray
    a: NDArray
    vx: NDArray | None = None
    yaw: NDArray | None = None

    def __post_init__(self) -> None:
        n = len(self.u)
        for name in ("vx", "yaw"):
            value = getattr(self, name)
            value = np.zeros(n) if value is None else np.asarray(value, dtype=float)
            if value.shape != (n,):
                raise ValueError(f"RailKinematics.{name} must have shape ({n},), got "
                                 f"{value.shape}")
            object.__setattr__(self, name, value)

    @classmethod
    def trusted(cls, u: NDArray, v: NDArray, a: NDArray, vx: NDArray | None = None,
                yaw: NDArray | None = None) -> RailKinematics:
        """Rail kinematics from float64 arrays of shape (n, 2) (and (n,) for ``vx`` and
        ``yaw``) the caller built itself, set as they are without the dataclass constructor
        (the same object it would make)."""
        kinematics = object.__new__(cls)
        fields = kinematics.__dict__
        fields["u"], fields["v"], fields["a"] = u, v, a
        fields["vx"] = np.zeros(u.shape[0]) if vx is None else vx
        fields["yaw"] = np.zeros(u.shape[0]) if yaw is None else yaw
        return kinematics

    @classmethod
    def of_packed(cls, values: NDArray) -> RailKinematics:
        """Rail kinematics from one array (n, 8) of :meth:`packed`'s columns (copies)."""
        values = np.asarray(values, dtype=float)
        return cls.trusted(values[:, 0:2].copy(), values[:, 2:4].copy(),
                           values[:, 4:6].copy(), values[:, 6].copy(), values[:, 7].copy())

    def packed(self) -> NDArray:
        """The rail motion as one array (n, 8), per point u_y, u_z, v_y, v_z, a_y, a_z, v_x, θ
        (the rail columns of :func:`vehicle_fmu.newton_kernel.bdf2_steps`)."""
        return np.concatenate([self.u, self.v, self.a, self.vx[:, None], self.yaw[:, None]],
                              axis=1)

    @classmethod
    def zeros(cls, n: int) -> RailKinematics:
        """Rigid, motionless rails (the embankment) at n points."""
        return cls(np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n),
                   np.zeros(n))

    def __len__(self) -> int:
        return len(self.u)
