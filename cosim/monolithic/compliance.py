"""The bridge step condensed onto the contact forces.

The bridge step (Newmark, end-of-step loads) is linear in the end-of-step rail forces, so
the rail motion at the end of the step is exactly

    r(F) = r_free + G·F,

with ``r_free`` the motion under the ground acceleration alone (forces zero) and ``G`` the
compliance of ``BridgeModel.rail_compliance(..., derivatives=True)`` rearranged per wheel
into the (u_y, u_z, v_y, v_z, a_y, a_z) order of :func:`cosim.monolithic.sensitivity.pack_rail`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bridge_fmu.model import BridgeModel, BridgeState
from cosim.monolithic.sensitivity import RAIL_COMPONENTS, pack_rail
from vehicle_fmu.contact_data import ContactPoints

__all__ = ["CondensedBridge", "condense_bridge"]


@dataclass(frozen=True)
class CondensedBridge:
    """Rail motion of one bridge step as an affine function of the contact forces.

    Attributes
    ----------
    free
        Rail motion with zero forces, shape (n, 6), zeros at inactive points.
    compliance
        ∂r/∂F, shape (6n, 3n): row 6i + j is rail value j of point i, column 3i' + c force
        component c (x_T, y_T, z_T) at point i'.
    """

    free: NDArray
    compliance: NDArray

    def rail(self, forces: NDArray) -> NDArray:
        """Rail motion (n, 6) under end-of-step forces (n, 3) [N]."""
        flat = self.free.ravel() + self.compliance @ np.asarray(forces, float).ravel()
        return flat.reshape(self.free.shape)


def condense_bridge(bridge: BridgeModel, state: BridgeState, h: float, points: ContactPoints,
                    ground_acc: NDArray, t_end: float) -> CondensedBridge:
    """Condense one bridge step from ``state`` over ``h`` [s] onto the forces at ``points``.

    ``points`` are the end-of-step contact points (inactive ones carry no load and see no
    motion); ``ground_acc`` the end-of-step ground acceleration in G [m/s²], shape (3,).
    """
    n = len(points)
    _, free = bridge.step(state, h, points, np.zeros((n, 3)), ground_acc, t_end=t_end)
    du, dv, da = bridge.rail_compliance(state, h, points, derivatives=True)
    g = np.empty((n, RAIL_COMPONENTS, 3 * n))
    for j, block in enumerate((du, dv, da)):
        g[:, 2 * j:2 * j + 2, :] = block.reshape(n, 2, 3 * n)
    on = points.active
    g[~on] = 0.0
    g.reshape(n, RAIL_COMPONENTS, n, 3)[:, :, ~on, :] = 0.0
    free = np.where(on[:, None], pack_rail(free), 0.0)
    return CondensedBridge(free, g.reshape(RAIL_COMPONENTS * n, 3 * n))
