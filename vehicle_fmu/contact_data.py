"""Data exchanged at the wheel–rail interface, shared by the bridge and vehicle physics.

Components are in the canted track frame T of the contact point's track (DEVELOPERS.md):
y_T in the track plane to the left, z_T normal to it, up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ContactPoints", "RailKinematics"]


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
        n = len(np.atleast_1d(self.s))
        object.__setattr__(self, "track", np.asarray(self.track, dtype=np.int64).reshape(n))
        for name in ("s", "v", "y"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), float).reshape(n))
        object.__setattr__(self, "active", np.asarray(self.active, dtype=bool).reshape(n))

    def __len__(self) -> int:
        return len(self.s)


@dataclass(frozen=True)
class RailKinematics:
    """Motion of the rail head at n contact points, components (y_T, z_T).

    Attributes
    ----------
    u
        Displacement from the undeformed position [m], shape (n, 2).
    v
        Total time derivative of ``u`` following the moving contact point [m/s], shape (n, 2).
    a
        Second total time derivative of ``u`` following the point [m/s²], shape (n, 2).
    """

    u: NDArray
    v: NDArray
    a: NDArray

    @classmethod
    def zeros(cls, n: int) -> RailKinematics:
        """Rigid, motionless rails (the embankment) at n points."""
        return cls(np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)))

    def __len__(self) -> int:
        return len(self.u)
