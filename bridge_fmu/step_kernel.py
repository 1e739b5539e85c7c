"""One step of the full bridge model at given contact points in one compiled call: the
nodal load of the rail forces, the Newmark solve and update, and the rail motion at the
points (the per-iteration part of :meth:`bridge_fmu.model.BridgeModel.step` for the full
integrator).

The same operations in the same order as the NumPy expressions and the kernels it joins
(:func:`bridge_fmu.rail_kernel.rail_load`, :func:`bridge_fmu.sparse_solve.triangular_solve`,
:func:`bridge_fmu.rail_kernel.rail_motion`, :meth:`bridge_fmu.newmark.FullIntegrator.step`),
so the results are theirs, bit for bit (``tests/unit/test_bridge_speed_step.py``). What it
saves is the Python between them, some twenty NumPy calls: a step of the paper bridge at 80
contact points took 73–76 µs through them and takes 61–72 µs (the monolithic solver's, with
its rail motion packed, 80–90 → 61–64 µs; ``docs/performance.md``). The kernel does not
check its indices: its caller checks the shapes (:meth:`BridgeModel.step
<bridge_fmu.model.BridgeModel.step>`).

Units: forces [N], dofs [m, rad] and their rates, ṡ [m/s].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bridge_fmu.rail_kernel import rail_load, rail_motion
from bridge_fmu.sparse_solve import triangular_solve

__all__ = ["FINITE", "NONFINITE_DISPLACEMENTS", "NONFINITE_LOADS", "NONFINITE_RAILS",
           "full_step", "read_only"]

FINITE = 0
"""Status of a step whose loads, displacements and rail motion are finite."""
NONFINITE_LOADS = 1
"""Status: a load is not finite (the step stopped there)."""
NONFINITE_DISPLACEMENTS = 2
"""Status: an end-of-step displacement is not finite (the step stopped there)."""
NONFINITE_RAILS = 3
"""Status: a rail velocity or acceleration is not finite."""


def read_only(x: object, dtype: type = float) -> np.ndarray:
    """``x`` as a C-contiguous read-only array of ``dtype`` (itself when it is one, else a
    read-only view or copy). numba compiles a kernel once per combination of its arguments'
    writeability: inputs passed through this share one compiled version whoever made them
    (the states' arrays are read-only, a caller's forces are not)."""
    y = np.ascontiguousarray(x, dtype=dtype)
    if y.flags.writeable:
        y = y.view()
        y.flags.writeable = False
    return y


@njit(cache=True)
def _all_finite(x):
    """Whether every entry of the vector ``x`` is finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _no_rail(n):
    """The rail motion's arrays of a step stopped before it (zeros), n points."""
    return np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n)


@njit(cache=True)
def full_step(indptr, indices, data, forces, active, ground, mass_term, damping_term,
              velocity_term, acceleration_term, rate_term, u0, v0, a0, h, gamma, factors,
              speed):
    """The end-of-step state and rail motion of a full Newmark step of the bridge.

    Parameters
    ----------
    indptr, indices, data
        CSR arrays of the points' stacked rail operator [N; ∂N/∂s; ∂²N/∂s²]
        (:class:`~bridge_fmu.rail_operator.RailOperator`).
    forces
        Forces on the rails at the n points (n, 3) [N], components (x_T, y_T, z_T); those of
        inactive points are not read (taken as zero).
    active
        Whether each point is on the deck (n,).
    ground
        The ground-acceleration term M·δ·a_g on the dofs (n_dofs,), subtracted from the
        load (zeros without a ground acceleration).
    mass_term, damping_term, velocity_term, acceleration_term, rate_term
        The step's force-independent terms (:class:`~bridge_fmu.newmark.StepStart`).
    u0, v0
        Start displacements and velocities (n_dofs,).
    a0, h, gamma
        1/(βh²) [1/s²], the step size [s] and Newmark's γ.
    factors
        The effective stiffness's factors
        (:attr:`~bridge_fmu.sparse_solve.FactorSolve.factors`).
    speed
        ṡ of each point [m/s] (n,).

    Returns
    -------
    status : int
        :data:`FINITE`, or which quantity is not finite (the arrays after it are then not
        computed; the rail motion zeros).
    u1, v1, acc : ndarray, shape (n_dofs,)
        End-of-step displacements, velocities and accelerations.
    rail : tuple of ndarray
        ``(u, v, a, vx, yaw)`` of :func:`~bridge_fmu.rail_kernel.rail_motion` at the points.
    packed : ndarray, shape (n, 8)
        The same per point side by side (u_y, u_z, v_y, v_z, a_y, a_z, v_x, θ), zero at the
        inactive points.
    """
    n = active.shape[0]
    n_dofs = u0.shape[0]
    flat = np.empty(3 * n)
    for i in range(n):
        for c in range(3):
            flat[3 * i + c] = forces[i, c] if active[i] else 0.0
    load = rail_load(indptr, indices, data, flat, n_dofs)
    for j in range(n_dofs):
        load[j] = load[j] - ground[j]
    u1 = np.empty(n_dofs)
    v1 = np.empty(n_dofs)
    acc = np.empty(n_dofs)
    if not _all_finite(load):
        return NONFINITE_LOADS, u1, v1, acc, _no_rail(n), np.zeros((n, 8))
    rhs = np.empty(n_dofs)
    for j in range(n_dofs):
        rhs[j] = (load[j] + mass_term[j]) + damping_term[j]
    l_ptr, l_idx, l_val, l_diag, u_ptr, u_idx, u_val, u_diag, perm_r, perm_c = factors
    triangular_solve(rhs, l_ptr, l_idx, l_val, l_diag, u_ptr, u_idx, u_val, u_diag, perm_r,
                     perm_c, u1)
    if not _all_finite(u1):
        return NONFINITE_DISPLACEMENTS, u1, v1, acc, _no_rail(n), np.zeros((n, 8))
    for j in range(n_dofs):
        acc[j] = (a0 * (u1[j] - u0[j]) - velocity_term[j]) - acceleration_term[j]
        v1[j] = v0[j] + h * (rate_term[j] + gamma * acc[j])
    rail = rail_motion(indptr, indices, data, u1, v1, acc, speed)
    ru, rv, ra, rvx, ryaw = rail
    status = FINITE
    packed = np.zeros((n, 8))
    for i in range(n):
        for c in range(2):
            if not (math.isfinite(rv[i, c]) and math.isfinite(ra[i, c])):
                status = NONFINITE_RAILS
        if active[i]:
            packed[i, 0], packed[i, 1] = ru[i, 0], ru[i, 1]
            packed[i, 2], packed[i, 3] = rv[i, 0], rv[i, 1]
            packed[i, 4], packed[i, 5] = ra[i, 0], ra[i, 1]
            packed[i, 6], packed[i, 7] = rvx[i], ryaw[i]
    return status, u1, v1, acc, rail, packed
