"""The bridge step's compliance at the contact points, and the contact Newton matrix built
from it.

The bridge step (Newmark, end-of-step loads) is linear in the end-of-step rail forces, so
the rail motion at the end of the step is exactly

    r(F) = r_free + G·F,

with ``r_free`` the motion under the ground acceleration alone (forces zero) and ``G`` the
compliance of ``BridgeModel.packed_rail_compliance``, per wheel in the (u_y, u_z, v_y, v_z,
a_y, a_z, v_x, θ) order of :func:`cosim.monolithic.sensitivity.pack_rail`.

The monolithic solver evaluates ``r(F)`` by the bridge step itself and uses ``G`` only in
its Newton matrix ``I − D·G`` (:class:`NewtonMatrix`), where a ``G`` kept from an earlier
step (contact points some wheel travels back) costs iterations, never accuracy (the
iterates' secant pairs correct the kept matrix, :mod:`cosim.monolithic.secant`).
:func:`condense_bridge` is the exact affine form of one step, the reference the solver's
tests compare with.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from scipy.linalg import lapack

from bridge_fmu.model import BridgeModel, BridgeState
from cosim.monolithic.sensitivity import RAIL_COMPONENTS, VehicleSensitivity, pack_rail
from vehicle_fmu.contact_data import ContactPoints

__all__ = ["CondensedBridge", "NewtonMatrix", "RailCompliance", "condense_bridge",
           "rail_compliance"]


@dataclass(frozen=True)
class CondensedBridge:
    """Rail motion of one bridge step as an affine function of the contact forces.

    Attributes
    ----------
    free
        Rail motion with zero forces, shape (n, 8), zeros at inactive points.
    compliance
        ∂r/∂F, shape (8n, 3n): row 8i + j is rail value j of point i, column 3i' + c force
        component c (x_T, y_T, z_T) at point i'.
    """

    free: NDArray
    compliance: NDArray

    def rail(self, forces: NDArray) -> NDArray:
        """Rail motion (n, 8) under end-of-step forces (n, 3) [N]."""
        flat = self.free.ravel() + self.compliance @ np.asarray(forces, float).ravel()
        return flat.reshape(self.free.shape)


@dataclass(frozen=True)
class RailCompliance:
    """A bridge compliance ∂r/∂F with the wheels and the step size it was built for.

    Attributes
    ----------
    matrix
        ∂r/∂F, shape (8n, 3n), as :attr:`CondensedBridge.compliance` (zero rows and columns
        at the points inactive when it was built).
    active
        Mask (n,) of the points active when it was built.
    h
        Step size [s] it was built for (the Newmark compliance scales with h²).
    """

    matrix: NDArray
    active: NDArray
    h: float

    def covers(self, active: NDArray, h: float) -> bool:
        """Whether it holds the rows and columns of every point in ``active`` for step
        size ``h`` [s]."""
        return self.h == h and bool(np.all(self.active[np.asarray(active, bool)]))


def rail_compliance(bridge: BridgeModel, state: BridgeState, h: float,
                    points: ContactPoints) -> RailCompliance:
    """The compliance ∂r/∂F of one bridge step over ``h`` [s] at the end-of-step ``points``.

    Rows and columns of the inactive points are zero. Exact: the step is linear in the
    forces (``state`` does not enter).
    """
    del state
    on = np.asarray(points.active, bool)
    return RailCompliance(bridge.packed_rail_compliance(h, points), on.copy(), float(h))


def condense_bridge(bridge: BridgeModel, state: BridgeState, h: float, points: ContactPoints,
                    ground_acc: NDArray, t_end: float) -> CondensedBridge:
    """Condense one bridge step from ``state`` over ``h`` [s] onto the forces at ``points``.

    ``points`` are the end-of-step contact points (inactive ones carry no load and see no
    motion); ``ground_acc`` the end-of-step ground acceleration in G [m/s²], shape (3,).
    """
    n = len(points)
    _, free = bridge.step(state, h, points, np.zeros((n, 3)), ground_acc, t_end=t_end)
    free = np.where(points.active[:, None], pack_rail(free), 0.0)
    return CondensedBridge(free, rail_compliance(bridge, state, h, points).matrix)


@dataclass(frozen=True)
class NewtonMatrix:
    """LU factors of the contact Newton matrix ``I − D·G`` on a set of active wheels.

    Attributes
    ----------
    compliance
        The bridge compliance ``G`` it was formed with.
    sensitivity
        The vehicles' ∂F/∂r blocks ``D`` it was formed with (None: a vehicle without).
    active
        Mask (n,) of the wheels whose force components are its rows and columns.
    lu
        :func:`scipy.linalg.lu_factor` of the matrix, size 3·(active wheels).
    """

    compliance: RailCompliance
    sensitivity: tuple[VehicleSensitivity | None, ...]
    active: NDArray
    lu: tuple[NDArray, NDArray]

    @classmethod
    def factor(cls, compliance: RailCompliance,
               sensitivity: Sequence[VehicleSensitivity | None], slots: Sequence[slice],
               active: NDArray) -> NewtonMatrix:
        """Form ``I − D·G`` on the ``active`` wheels and factor it.

        ``D`` is block diagonal (vehicle m's block acts on its wheels ``slots[m]``), so
        ``D·G`` is formed one vehicle's rows at a time; a vehicle without a sensitivity
        contributes zero rows. ``compliance`` must cover ``active``.
        """
        active = np.asarray(active, bool)
        rows = np.flatnonzero(np.repeat(active, 3))
        g_on = compliance.matrix[:, rows]
        dg = np.zeros((len(rows), len(rows)))
        row = 0
        for sl, stored in zip(slots, sensitivity, strict=True):
            on = active[sl]
            if not on.any():
                continue
            local_rows = np.flatnonzero(np.repeat(on, 3))
            if stored is not None:
                local_cols = np.flatnonzero(np.repeat(on, RAIL_COMPONENTS))
                cols = RAIL_COMPONENTS * sl.start + local_cols
                dg[row:row + len(local_rows)] = (
                    stored.matrix[local_rows][:, local_cols] @ g_on[cols])
            row += len(local_rows)
        lu = scipy.linalg.lu_factor(np.eye(len(rows)) - dg)
        return cls(compliance, tuple(sensitivity), active.copy(), lu)

    def serves(self, active: NDArray, h: float,
               sensitivity: Sequence[VehicleSensitivity | None]) -> bool:
        """Whether these factors are those of the wheels ``active``, step size ``h`` [s]
        and the sensitivities ``sensitivity`` (the same objects)."""
        return (self.compliance.h == h and np.array_equal(self.active, active)
                and len(self.sensitivity) == len(sensitivity)
                and all(a is b for a, b in zip(self.sensitivity, sensitivity, strict=True)))

    def solve(self, residual: NDArray) -> NDArray:
        """The Newton correction ``(I − D·G)⁻¹·residual`` (residual on the active wheels'
        force components, shape (3·active,) [N], or several residuals as the columns of a
        (3·active, k) array).

        LAPACK's ``getrs`` on the factors, as :func:`scipy.linalg.lu_solve` calls it (the
        same result, bit for bit), without that wrapper's checks of finite values and
        shapes: the factors are finite and the shape is the caller's (a few µs of arithmetic
        against 25–60 µs through the wrapper, several calls per monolithic step).
        """
        x, info = lapack.dgetrs(self.lu[0], self.lu[1], residual)
        if info:
            raise ValueError(f"LAPACK getrs: illegal argument {-info}")
        return x
