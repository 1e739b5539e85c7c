"""Compiled Newton iteration of one implicit vehicle step (the hot path of
:meth:`vehicle_fmu.model.VehicleModel.step`).

The equations are those of :meth:`VehicleModel._evaluate` and of the Newton loop in
``VehicleModel.step`` (see :mod:`vehicle_fmu.model`): the same residual, the same analytic
Jacobian, the same convergence test, evaluated in the same order, so that the results agree
with the NumPy formulation to round-off (``tests/unit/test_vehicle_newton_kernel.py``).
What differs is only how the work is laid out:

- the kernel is compiled with numba, so the ~80 small array operations of an evaluation do
  not each pay NumPy's per-call overhead;
- the creep terms touch, for each wheel, only the few coordinates of its wheelset
  (``wheel_dofs``): the creep Jacobian's outer products are formed on those blocks instead of
  over all ``n_dof`` × ``n_dof`` entries;
- the reduction T of rigid contact (one unit entry per column plus the roll-from-lateral
  entries λ/β) is applied as a list of its non-zero entries, sorted by row
  (``t_rows``, ``t_cols``, ``t_vals``; ``t_row_start`` indexes each row's entries);
- the state-dependent Jacobian terms (creep and Hertz per wheel block, gyroscopic pairs) are
  added to a frame-fixed part formed once per instant and step size (:func:`newton_base`).

:func:`bdf2_step_into` is the same step for the vehicle FMU: the rail motion read from its
packed input rows, the outputs written into its buffers.

:func:`bdf2_step`, the one call a step makes, also forms what ``VehicleModel.step`` returns
from the solution (:func:`bdf2_solve`): the end-of-step state's arrays with the contact-loss
times, the forces on the rails and the wheel indices (:func:`wheel_indices`) and the car-body
floor accelerations (:func:`floor_kinematics`, also used by :mod:`vehicle_fmu.outputs`), by the
same operations as the NumPy code they replace, so the values are the same bit for bit
(``tests/unit/test_vehicle_speed_step.py``). Its arguments are positional, in the order of the
call, :data:`INSTANT_ARGS` and :data:`CONSTANT_ARGS`, so that a call passes two prepared
tuples; the output kernels live in this module because numba's cache of a compiled function
is not invalidated when a function it calls in another module changes.

The kernels are compiled with numba's NumPy error model (``error_model='numpy'``): a float
division by zero gives an infinity or NaN instead of raising, which spares the check before
each division. Every division here is guarded (the creep law's by its zero-load case, the
factorisation's pivot by its singularity test, Q/P by P > 0) or has a divisor that is not
zero for a model whose parameters pass its checks (the wheel radius, the speed, the level
static loads, √(1 + λ²)), and a NaN that non-finite inputs bring in fails the Newton test, so
the step raises ``VehicleStepError`` as before (``tests/unit/test_vehicle_speed_newton.py``).
The results are those of the default error model bit for bit; a step from scratch in ten
vehicles' batch is about 4 % faster (``benchmarks/warm_steps.py``, ``docs/performance.md``).

Units are those of the model: coordinates [m, rad], forces [N, N·m], times [s]. Arrays are
float64 and C-contiguous; shapes use n (DOF), nx (independent DOF), nw (wheels), nb (bodies).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.typed import List

__all__ = ["CONSTANT_ARGS", "INSTANT_ARGS", "RAIL_COLUMNS", "REFRESH_RATE", "WARM_TIGHTENING",
           "CreepConstants", "bdf2_solve", "bdf2_step", "bdf2_step_into", "bdf2_steps",
           "creep_forces", "floor_kinematics", "lu_factor", "lu_solve", "newton_base",
           "newton_step", "typed_list", "wheel_indices"]

#: Newton's matrix is formed anew when an increment falls by less than this ratio of the one
#: before (:func:`newton_step`); with 0.25 the paper case takes 3.5 iterations a step
#: instead of the full method's 3.0, mostly with one factorisation (docs/vehicle.md)
REFRESH_RATE = 0.25

WARM_TIGHTENING = 1e-3
"""A step started from kept factors (``reuse``) also needs the error its last increment
leaves, estimated from the iteration's rate (:func:`_remaining`), below this fraction of the
increment and normal-force tests. A kept matrix converges linearly, so the last increment
bounds the error only to within the rate, and a matrix kept from another rail motion may
converge more slowly than the one a step from scratch forms at its start: so tightened, a
warm step's result lies at least as close to the solution as that of the step from
scratch, and the two agree within the latter's precision."""

#: f11, f22 ∝ a·b, f23 ∝ (a·b)^1.5, f33 ∝ (a·b)² (see vehicle_fmu.creep)
_AREA_POWERS = (1.0, 1.0, 1.5, 2.0)


class CreepConstants:
    """Constants of the creep law of one vehicle, as the kernel takes them.

    ``size`` k with c = (k·N)^(1/3) [m³/N], ``semi_axes`` (m_a, m_b) of the ellipse,
    ``coefficients`` G·scale·(C11, C22, C23, C33) [Pa], ``friction`` μ (see
    :class:`vehicle_fmu.creep.CreepLaw`).
    """

    def __init__(self, law) -> None:
        size, m_a, m_b, cij = law._ellipse
        self.size = float(size)
        self.semi_axes = (float(m_a), float(m_b))
        self.coefficients = np.ascontiguousarray(
            np.asarray(cij, dtype=float) * law.shear_modulus * law.scale)
        self.friction = float(law.friction)


@njit(cache=True, error_model='numpy')
def creep_forces(xi, magnitude, size, m_a, m_b, coef, friction):
    """Shen–Hedrick–Elkins creep forces of nw contacts (``CreepLaw.forces``).

    Parameters
    ----------
    xi
        Creepages (ξx, ξy, φ), (nw, 3).
    magnitude
        Normal force magnitudes [N], (nw,).
    size, m_a, m_b, coef, friction
        See :class:`CreepConstants`.

    Returns
    -------
    forces (nw, 3), jacobian ∂F/∂ξ (nw, 3, 3), normal_rate ∂F/∂N (nw, 3).
    """
    nw = xi.shape[0]
    forces = np.zeros((nw, 3))
    jac = np.zeros((nw, 3, 3))
    rate = np.zeros((nw, 3))
    for k in range(nw):
        n_k = magnitude[k]
        c = np.cbrt(size * max(n_k, 0.0))
        ab = (m_a * c) * (m_b * c)
        f11 = ab ** _AREA_POWERS[0] * coef[0]
        f22 = ab ** _AREA_POWERS[1] * coef[1]
        f23 = ab ** _AREA_POWERS[2] * coef[2]
        f33 = ab ** _AREA_POWERS[3] * coef[3]
        safe = n_k if n_k > 0 else 1.0
        r11 = f11 * (_AREA_POWERS[0] * 2.0 / 3.0) / safe
        r22 = f22 * (_AREA_POWERS[1] * 2.0 / 3.0) / safe
        r23 = f23 * (_AREA_POWERS[2] * 2.0 / 3.0) / safe
        r33 = f33 * (_AREA_POWERS[3] * 2.0 / 3.0) / safe
        xi_x, xi_y, spin = xi[k, 0], xi[k, 1], xi[k, 2]
        fx = -f11 * xi_x
        fy = -f22 * xi_y - f23 * spin
        mz = f23 * xi_y - f33 * spin
        limit = friction * max(n_k, 0.0)
        if not limit > 0.0:
            continue  # no load: no force, zero derivatives
        resultant = math.hypot(fx, fy)
        u = resultant / limit
        if u <= 3.0:
            eps = 1.0 - u / 3.0 + u**2 / 27.0
            deps_du = -1.0 / 3.0 + 2.0 * u / 27.0
        else:
            eps = 1.0 / u
            deps_du = -1.0 / u**2
        inv_res = 1.0 / resultant if resultant > 0.0 else 0.0
        g = inv_res * (deps_du / limit)
        d0, d1, d2 = -f11 * fx * g, -f22 * fy * g, -f23 * fy * g
        f_lin = (fx, fy, mz)
        lin = ((-f11, 0.0, 0.0), (0.0, -f22, -f23), (0.0, f23, -f33))
        for i in range(3):
            forces[k, i] = eps * f_lin[i]
            jac[k, i, 0] = eps * lin[i][0] + f_lin[i] * d0
            jac[k, i, 1] = eps * lin[i][1] + f_lin[i] * d1
            jac[k, i, 2] = eps * lin[i][2] + f_lin[i] * d2
        lr = (-r11 * xi_x, -r22 * xi_y - r23 * spin, r23 * xi_y - r33 * spin)
        res_rate = (fx * lr[0] + fy * lr[1]) / resultant if resultant > 0.0 else 0.0
        u_rate = res_rate / limit - u / n_k
        for i in range(3):
            rate[k, i] = eps * lr[i] + f_lin[i] * (deps_du * u_rate)
    return forces, jac, rate


@njit(cache=True, error_model='numpy')
def _evaluate(q, qd, force_base, stiffness0, damping0, xq, xi0,
              frame_rate, inertia, spin_momentum, rot_dof, rot_body, rot_axis,
              pair_rows, pair_cols, pair_body, pair_i, pair_j,
              gap, c_u, creep_v, wheel_dofs, creep_map_loc, root, hertz, hertz_stiffness,
              normal, size, m_a, m_b, coef, friction, rail_u, wheel_y, wheel_roll,
              wheel_y_loc, wheel_roll_loc, tilt, roll_lever):
    """One evaluation of ``VehicleModel._evaluate``: F, the parts of −∂F/∂q and −∂F/∂q̇ beyond
    the frame-fixed K0 and C0, N, ∂F/∂N, ξ, creep.

    The normal forces' turn by the gap's second-order part (:mod:`vehicle_fmu.contact`) acts
    on each wheel's wheelset lateral displacement and roll (``wheel_y``, ``wheel_roll``; at
    ``wheel_y_loc``, ``wheel_roll_loc`` among its ``wheel_dofs``), with the rails' lateral
    displacements ``rail_u[:, 0]`` (rail_u (nw, 2)).

    The state-dependent Jacobian parts are sparse and returned so: the creep and Hertz terms
    of wheel k on its own coordinates ``wheel_dofs[k]`` as blocks (nw, m, m) of −∂F/∂q and
    −∂F/∂q̇, and the gyroscopic terms of −∂F/∂q̇ at the pairs (``pair_rows``, ``pair_cols``).
    """
    n = q.shape[0]
    nw = gap.shape[0]
    nb = frame_rate.shape[0]
    m = wheel_dofs.shape[1]
    force = force_base - stiffness0 @ q - damping0 @ qd
    block_q = np.zeros((nw, m, m))
    block_qd = np.zeros((nw, m, m))
    gyro = np.empty(pair_rows.shape[0])
    # gyroscopic moments −ω × (I·ω + h_s), ω = v·Ω + θ̇, and their θ̇-derivative
    omega = frame_rate.copy()
    for r in range(rot_dof.shape[0]):
        omega[rot_body[r], rot_axis[r]] += qd[rot_dof[r]]
    moment = np.empty((nb, 3))
    d_rot = np.empty((nb, 3, 3))
    for b in range(nb):
        w0, w1, w2 = omega[b, 0], omega[b, 1], omega[b, 2]
        i0, i1, i2 = inertia[b, 0], inertia[b, 1], inertia[b, 2]
        h0, h1, h2 = i0 * w0, i1 * w1 + spin_momentum[b], i2 * w2
        moment[b, 0] = -(w1 * h2 - w2 * h1)
        moment[b, 1] = -(w2 * h0 - w0 * h2)
        moment[b, 2] = -(w0 * h1 - w1 * h0)
        # −(ω̃·diag(I) − h̃)
        d_rot[b, 0, 0] = 0.0
        d_rot[b, 0, 1] = -(-w2 * i1 + h2)
        d_rot[b, 0, 2] = -(w1 * i2 - h1)
        d_rot[b, 1, 0] = -(w2 * i0 - h2)
        d_rot[b, 1, 1] = 0.0
        d_rot[b, 1, 2] = -(-w0 * i2 + h0)
        d_rot[b, 2, 0] = -(-w1 * i0 + h1)
        d_rot[b, 2, 1] = -(w0 * i1 - h0)
        d_rot[b, 2, 2] = 0.0
    for r in range(rot_dof.shape[0]):
        force[rot_dof[r]] += moment[rot_body[r], rot_axis[r]]
    for e in range(pair_rows.shape[0]):
        gyro[e] = -d_rot[pair_body[e], pair_i[e], pair_j[e]]
    stiff = np.zeros(nw)
    if hertz:
        normal = np.empty(nw)
        for k in range(nw):
            g_k = -c_u[k]
            for j in range(n):
                g_k += gap[k, j] * q[j]
            pen = max(-g_k, 0.0)
            normal[k] = hertz_stiffness * pen**1.5
            stiff[k] = 1.5 * hertz_stiffness * math.sqrt(pen)
        for k in range(nw):
            for i in range(n):
                force[i] += gap[k, i] * normal[k]
            if stiff[k] != 0.0:  # Gᵀ·C_H'·G on the wheel's coordinates
                for a in range(m):
                    for c in range(m):
                        block_q[k, a, c] += (gap[k, wheel_dofs[k, a]] * stiff[k]
                                             * gap[k, wheel_dofs[k, c]])
    # creepages ξ = X_q·q + X_v·q̇ + ξ0 on each wheel's own coordinates
    xi = xi0.copy()
    for k in range(nw):
        for i in range(3):
            acc = 0.0
            for a in range(m):
                d = np.uint64(wheel_dofs[k, a])
                acc += xq[k, i, d] * q[d] + creep_v[k, i, d] * qd[d]
            xi[k, i] += acc
    magnitude = np.empty(nw)
    for k in range(nw):
        magnitude[k] = max(normal[k], 0.0) * root
    creep, dcreep, dcreep_dn = creep_forces(xi, magnitude, size, m_a, m_b, coef, friction)
    d_dn = np.zeros((n, nw))
    for k in range(nw):
        for a in range(m):
            d = np.uint64(wheel_dofs[k, a])
            f_d = 0.0
            r_d = 0.0
            for i in range(3):
                f_d += creep_map_loc[k, a, i] * creep[k, i]
                r_d += creep_map_loc[k, a, i] * dcreep_dn[k, i] * root
            force[d] += f_d
            d_dn[d, k] += r_d
        # −∂(creep map · F(ξ))/∂q on the wheel's block: cmap · (∂F/∂ξ) · X
        for a in range(m):
            for c in range(m):
                col = np.uint64(wheel_dofs[k, c])
                s_q = 0.0
                s_v = 0.0
                for i in range(3):
                    ci = creep_map_loc[k, a, i]
                    if ci == 0.0:
                        continue
                    for j in range(3):
                        s_q += ci * dcreep[k, i, j] * xq[k, j, col]
                        s_v += ci * dcreep[k, i, j] * creep_v[k, j, col]
                block_q[k, a, c] -= s_q
                block_qd[k, a, c] -= s_v
    # the normal forces turned by the gap's second-order part: N·∂g2/∂q on (y, roll)
    for k in range(nw):
        iy, ir = wheel_y[k], wheel_roll[k]
        phi = q[ir]
        turn_y = -tilt * phi
        turn_r = -tilt * (q[iy] - rail_u[k, 0]) - roll_lever * phi
        force[iy] += turn_y * normal[k]
        force[ir] += turn_r * normal[k]
        d_dn[iy, k] += turn_y
        d_dn[ir, k] += turn_r
        ay, ar = wheel_y_loc[k], wheel_roll_loc[k]
        block_q[k, ay, ar] += tilt * normal[k]
        block_q[k, ar, ay] += tilt * normal[k]
        block_q[k, ar, ar] += roll_lever * normal[k]
    if hertz:  # ∂F/∂N · C_H' · G: rows of the wheel's creep map, columns of its gap
        for k in range(nw):
            if stiff[k] != 0.0:
                for a in range(m):
                    r_k = d_dn[wheel_dofs[k, a], k]
                    if r_k != 0.0:
                        for c in range(m):
                            block_q[k, a, c] += r_k * stiff[k] * gap[k, wheel_dofs[k, c]]
    return force, block_q, block_qd, gyro, normal, d_dn, xi, creep


@njit(cache=True, error_model='numpy')
def _expand(t_rows, t_cols, t_vals, ind_part, rail_part):
    """q = T·ind + E·c with T given by its non-zero entries and E·c formed by the caller
    (``rail_part``, not changed: E·c of the rail offsets is the same at every iteration
    of a step)."""
    out = rail_part.copy()
    for e in range(t_rows.shape[0]):
        out[np.uint64(t_rows[e])] += t_vals[e] * ind_part[np.uint64(t_cols[e])]
    return out


@njit(cache=True, error_model='numpy')
def newton_base(stiffness0, damping0, bh, t_rows, t_cols, t_vals, reduced_mass,
                normal_scaled):
    """The frame-fixed part of the Newton matrix for one geometry and step: with
    B0 = bh·C0 + bh²·K0, returns (TᵀMT + Tᵀ·B0·T, S_N·M⁻¹·B0·T); an iteration adds only the
    sparse state-dependent terms."""
    n = stiffness0.shape[0]
    nx = reduced_mass.shape[0]
    d_dx = np.zeros((n, nx))
    for e in range(t_rows.shape[0]):
        r, c, v = t_rows[e], t_cols[e], t_vals[e]
        for i in range(n):
            d_dx[i, c] += v * (bh * damping0[i, r] + bh**2 * stiffness0[i, r])
    jac = reduced_mass.copy()
    for e in range(t_rows.shape[0]):
        r, c, v = t_rows[e], t_cols[e], t_vals[e]
        for j in range(nx):
            jac[c, j] += v * d_dx[r, j]
    return jac, normal_scaled @ d_dx


@njit(cache=True, error_model='numpy')
def _remaining(increment, last):
    """The error left after an iteration's ``increment`` by the rate of a linearly
    converging iteration, ``increment / last`` (``REFRESH_RATE`` when there is no earlier
    increment, the slowest rate the iteration keeps its matrix at; infinite when it does not
    contract, after a zero increment, or with NaN): increment·rate/(1 − rate)."""
    if increment == 0.0:
        return 0.0
    if not last > 0.0:  # a zero (or NaN) increment before this one: no rate to go by
        return np.inf
    rate = increment / last if last < np.inf else REFRESH_RATE
    if not rate < 1.0:
        return np.inf
    return increment * rate / (1.0 - rate)


@njit(cache=True, error_model='numpy')
def newton_step(pos_pred, vel_pred, x0, normal0, bh, c_u, rail_u_part, rail_v_part,
                rail_a_part, xi0, ground_acc, force0, ground, stiffness0, damping0, xq,
                frame_rate, inertia, spin_momentum, rot_dof, rot_body, rot_axis,
                pair_rows, pair_cols, pair_body, pair_i, pair_j,
                gap, creep_v, wheel_dofs, creep_map_loc, root, hertz, hertz_stiffness,
                size, m_a, m_b, coef, friction,
                t_rows, t_cols, t_vals, t_row_start, mass, normal_solve, base_jac,
                base_lower, normal_of_x, normal_scaled, rigid, tol, max_iter, weight, rail_u,
                wheel_y, wheel_roll, wheel_y_loc, wheel_roll_loc, tilt, roll_lever, factors,
                pivots, reuse):
    """Newton's method on the end-of-step accelerations (and, rigid, the normal forces),
    with the matrix kept while it serves.

    The Newton matrix is assembled and factored (:func:`lu_factor`) at the first iteration
    and kept for the next ones (each then costs an evaluation of the residual and two
    triangular solves); it is formed anew at the state of the next iteration when an
    increment falls by less than :data:`REFRESH_RATE` of the one before (the iteration
    slowed). The convergence test is that of the full Newton method: the last increment
    below ``tol`` and the normal-force change below 1e-8 of the weight, so the solution is
    the same to that tolerance; the result depends on the arguments only.

    ``c_u`` (nw,) holds the rail offsets of the end-of-step rail motion, ``rail_u_part``,
    ``rail_v_part`` and ``rail_a_part`` (n,) their part E·c of the coordinates, velocities
    and accelerations (:func:`bdf2_solve` forms them once a step).

    ``factors`` (at least (nx + nw, nx + nw)) and ``pivots`` (nx + nw,) receive the factors
    of every matrix formed (rigid: the order nx + nw bordered matrix, Hertz: the order nx
    one, in the leading block). With ``reuse`` the iteration starts from the factors they
    hold instead of forming the matrix: those of a step from the same start state with the
    same coefficients and nearly the same inputs (a repeated step under a corrected rail
    motion, started from its solution), which a slowed iteration replaces as above.

    Returns ``(x, normal, creep, xi, iterations, increment)``: the independent accelerations
    x (nx,), the normal forces N (nw,) (Hertz: those of the last evaluation), the creep forces
    and creepages of the last evaluation (nw, 3), the iterations taken (0 if the increment did
    not fall below ``tol`` within ``max_iter``), and the last increment [m].
    """
    n = mass.shape[0]
    nx = x0.shape[0]
    nw = gap.shape[0]
    x = x0.copy()
    normal = normal0.copy()
    full = np.zeros((nx + nw, nx + nw))
    rhs = np.empty(nx + nw)
    increment = np.inf
    creep = np.zeros((nw, 3))
    xi = np.zeros((nw, 3))
    ev_normal = normal.copy()
    iterations = 0
    piv = pivots
    order = nx + nw if rigid else nx
    if reuse:
        matrix = np.ascontiguousarray(factors[:order, :order])
        refresh = False
    else:
        matrix = full  # the factors kept: of `full` (rigid) or of the reduced Jacobian
        refresh = True
    last = np.inf
    last_change = np.inf
    force_base = force0 + ground @ ground_acc  # the loads that do not change within it
    for iteration in range(max_iter):
        q = _expand(t_rows, t_cols, t_vals, pos_pred + bh**2 * x, rail_u_part)
        qd = _expand(t_rows, t_cols, t_vals, vel_pred + bh * x, rail_v_part)
        qdd = _expand(t_rows, t_cols, t_vals, x, rail_a_part)
        force, block_q, block_qd, gyro, ev_normal, d_dn, xi, creep = _evaluate(
            q, qd, force_base, stiffness0, damping0, xq, xi0, frame_rate,
            inertia, spin_momentum, rot_dof, rot_body, rot_axis, pair_rows, pair_cols,
            pair_body, pair_i, pair_j, gap, c_u, creep_v, wheel_dofs, creep_map_loc, root,
            hertz, hertz_stiffness, normal, size, m_a, m_b, coef, friction, rail_u, wheel_y,
            wheel_roll, wheel_y_loc, wheel_roll_loc, tilt, roll_lever)
        # residual Tᵀ(M·q̈ − F), d_dx = (bh·Kqd + bh²·Kq)·T, jac = TᵀMT + Tᵀ·d_dx
        gen = mass * qdd - force
        residual = np.zeros(nx)
        for e in range(t_rows.shape[0]):
            residual[np.uint64(t_cols[e])] += t_vals[e] * gen[np.uint64(t_rows[e])]
        if rigid:  # N − S_N(q̈ − M⁻¹F) = 0 alongside the reduced equations
            acc_free = qdd - force / mass
            res_n = normal - normal_solve @ acc_free
            for i in range(nx):
                rhs[i] = -residual[i]
            for k in range(nw):
                rhs[nx + k] = -res_n[k]
        if refresh:
            # (bh·ΔKqd + bh²·ΔKq)·T of the sparse state-dependent terms, by T's rows
            delta = np.zeros((n, nx))
            m = wheel_dofs.shape[1]
            for k in range(nw):
                for a in range(m):
                    r = wheel_dofs[k, a]
                    for c in range(m):
                        b = bh * block_qd[k, a, c] + bh**2 * block_q[k, a, c]
                        if b != 0.0:
                            rc = wheel_dofs[k, c]
                            for p in range(t_row_start[rc], t_row_start[rc + 1]):
                                delta[r, t_cols[p]] += b * t_vals[p]
            for e in range(pair_rows.shape[0]):
                b = bh * gyro[e]
                rc = pair_cols[e]
                for p in range(t_row_start[rc], t_row_start[rc + 1]):
                    delta[pair_rows[e], t_cols[p]] += b * t_vals[p]
            jac = base_jac.copy()
            for e in range(t_rows.shape[0]):
                r, c, v = t_rows[e], t_cols[e], t_vals[e]
                for j in range(nx):
                    jac[c, j] += v * delta[r, j]
            if rigid:
                for i in range(nx):
                    for j in range(nx):
                        full[i, j] = jac[i, j]
                    for k in range(nw):
                        full[i, nx + k] = 0.0
                for e in range(t_rows.shape[0]):
                    r, c, v = t_rows[e], t_cols[e], t_vals[e]
                    for k in range(nw):
                        full[c, nx + k] -= v * d_dn[r, k]
                lower = base_lower + normal_scaled @ delta
                corner = normal_scaled @ d_dn
                for k in range(nw):
                    for j in range(nx):
                        full[nx + k, j] = -normal_of_x[k, j] - lower[k, j]
                    for j in range(nw):
                        full[nx + k, nx + j] = corner[k, j] + (1.0 if j == k else 0.0)
            matrix = full if rigid else jac
            lu_factor(matrix, piv)
            factors[:order, :order] = matrix
            refresh = False
        if rigid:
            sol = lu_solve(matrix, piv, rhs)
            dx = sol[:nx]
            dn = sol[nx:]
            normal = normal + dn
            change = np.max(np.abs(dn)) if nw else 0.0
        else:
            dx = lu_solve(matrix, piv, -residual)
            change = 0.0
        x = x + dx
        increment = bh**2 * np.max(np.abs(dx))
        if increment < tol and change < 1e-8 * weight and (not reuse or (
                _remaining(increment, last) < WARM_TIGHTENING * tol
                and _remaining(change, last_change) < WARM_TIGHTENING * 1e-8 * weight)):
            iterations = iteration + 1
            break
        if increment > REFRESH_RATE * last:
            refresh = True
        last = increment
        last_change = change
    if not rigid:
        normal = ev_normal
    return x, normal, creep, xi, iterations, increment


@njit(cache=True, error_model='numpy')
def lu_factor(a, piv):
    """LU factorisation with partial pivoting in place: ``a`` (n, n) becomes L (unit lower,
    below the diagonal) and U (upper), ``piv`` (n,) the row swapped with row k at step k
    (the largest magnitude of the column; the first of equal ones), as LAPACK's getrf.
    Raises ``numpy.linalg.LinAlgError`` for a singular matrix (a zero pivot), as
    ``numpy.linalg.solve``."""
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > big:
                big = v
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                t = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = t
        if a[k, k] == 0.0:
            raise np.linalg.LinAlgError("Matrix is singular.")
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            f = a[i, k] * inv
            a[i, k] = f
            if f != 0.0:
                # an unsigned index: no wraparound test of a negative one, so the loop is
                # vectorised (the same operations; a 38 × 38 matrix in 6.1 instead of 12.7 µs)
                for j in range(np.uint64(k + 1), np.uint64(n)):
                    a[i, j] -= f * a[k, j]


@njit(cache=True, error_model='numpy')
def lu_solve(lu, piv, b):
    """The solution x of A·x = b from :func:`lu_factor`'s ``lu`` and ``piv`` (a new
    array)."""
    n = b.shape[0]
    x = b.copy()
    for k in range(n):
        p = piv[k]
        if p != k:
            t = x[k]
            x[k] = x[p]
            x[p] = t
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= lu[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * x[j]
        x[i] = s / lu[i, i]
    return x


@njit(cache=True, error_model='numpy')
def _rail_offset(rail, side, conicity):
    """c_k = u_z − σλu_y of rail motions (nw, 2) (``ContactGeometry.rail_offset``)."""
    return rail[:, 1] - side * conicity * rail[:, 0]


@njit(cache=True, error_model='numpy')
def bdf2_solve(q0, qd0, q_prev, qd_prev, x0, normal0, ind, a1, a2, bh, rail_u, rail_v,
              rail_a, rail_vx, rail_yaw, yaw_rate, side, conicity, semi_spacing,
              wheel_radius, speed, ground_acc, force0, ground, stiffness0, damping0, xq,
              frame_rate, inertia, spin_momentum, rot_dof, rot_body, rot_axis, pair_rows,
              pair_cols, pair_body, pair_i, pair_j, gap, creep_v, wheel_dofs, creep_map_loc,
              root, hertz, hertz_stiffness, size, m_a, m_b, coef, friction, t_rows, t_cols,
              t_vals, t_row_start, rail_map, mass, normal_solve, base_jac, base_lower,
              normal_of_x, normal_scaled, rigid, tol, max_iter, weight, wheel_y, wheel_roll,
              wheel_y_loc, wheel_roll_loc, tilt, roll_lever, factors, pivots, reuse):
    """The solution of one variable-step BDF2 step of ``VehicleModel.step`` from its start
    state (the numerical part of :func:`bdf2_step`).

    ``x0`` and ``normal0`` start Newton's method (the start state's independent
    accelerations and normal forces, or the solution of a previous call with the same start
    state and nearly the same inputs). Predictor (coefficients a1, a2 and β·h = ``bh`` of
    the step), rail offsets of the end-of-step rail motion (nw, 2 each: y, z components;
    ``rail_vx`` (nw,) the rail material's velocity along the track, ``rail_yaw`` (nw,) the
    rail's yaw ∂u_y/∂s), the creepages' constant part,
    :func:`newton_step`, and the end-of-step coordinates. Returns
    ``(q, q̇, q̈, N, creep, ξ, iterations, increment)`` (iterations 0: not converged).
    """
    vel_pred = a1 * qd0[ind] + a2 * qd_prev[ind]
    pos_pred = a1 * q0[ind] + a2 * q_prev[ind] + bh * vel_pred
    c_u = _rail_offset(rail_u, side, conicity)
    c_v = _rail_offset(rail_v, side, conicity)
    c_a = _rail_offset(rail_a, side, conicity)
    rail_u_part = rail_map @ c_u  # E·c of the rail offsets, the same at every iteration
    rail_v_part = rail_map @ c_v
    rail_a_part = rail_map @ c_a
    nw = side.shape[0]
    xi0 = np.empty((nw, 3))
    for k in range(nw):  # ContactGeometry.creepage_constant
        sl = side[k] * conicity
        xi0[k, 0] = (-yaw_rate[k] * side[k] * semi_spacing + sl * rail_u[k, 0] / wheel_radius
                     - rail_vx[k] / speed)
        xi0[k, 1] = -rail_v[k, 0] / speed + rail_yaw[k]
        xi0[k, 2] = yaw_rate[k] - sl / wheel_radius
    x, normal, creep, xi, iterations, increment = newton_step(
        pos_pred, vel_pred, x0, normal0, bh, c_u, rail_u_part, rail_v_part, rail_a_part, xi0,
        ground_acc, force0, ground, stiffness0, damping0, xq, frame_rate, inertia,
        spin_momentum, rot_dof, rot_body, rot_axis, pair_rows, pair_cols, pair_body, pair_i,
        pair_j, gap, creep_v, wheel_dofs, creep_map_loc, root, hertz, hertz_stiffness, size,
        m_a, m_b, coef, friction, t_rows, t_cols, t_vals, t_row_start, mass, normal_solve,
        base_jac, base_lower, normal_of_x, normal_scaled, rigid, tol, max_iter, weight, rail_u,
        wheel_y, wheel_roll, wheel_y_loc, wheel_roll_loc, tilt, roll_lever, factors, pivots,
        reuse)
    q = _expand(t_rows, t_cols, t_vals, pos_pred + bh**2 * x, rail_u_part)
    qd = _expand(t_rows, t_cols, t_vals, vel_pred + bh * x, rail_v_part)
    qdd = _expand(t_rows, t_cols, t_vals, x, rail_a_part)
    return q, qd, qdd, normal, creep, xi, iterations, increment


@njit(cache=True, error_model='numpy')
def wheel_indices(normal, creep, side, conicity, static_loads, q, wheel_roll, tilt, force,
                  out):
    """The forces on the rails, minus :meth:`ContactGeometry.wheel_forces` (the rail's force
    on the wheel: creep Fx; Fy along the contact plane (0, 1, σλ)/√(1 + λ²) plus the normal
    force's lateral part −(σλ + tilt·φ)N, φ = q[wheel_roll] the wheelset's roll; N plus
    σλ·Fy/√(1 + λ²)), into ``force`` (nw, 3) [N, T components], and P, Q, Q/P (NaN where
    P ≤ 0) and ΔP/P_static into the rows of ``out`` (4, nw)
    (:func:`vehicle_fmu.outputs.wheel_outputs`).

    P = −F_z and Q = σ·F_y of the force F on the rail: Q [N] is the lateral force on the
    rail, positive towards its field side (pushing the rail outwards: +y_T for a left
    wheel, σ = +1, −y_T for a right one), so that Q/P > 0 is the derailment direction."""
    root = np.sqrt(1.0 + conicity**2)
    for k in range(normal.shape[0]):
        lateral = (creep[k, 1] / root
                   - (side[k] * conicity + tilt * q[wheel_roll[k]]) * normal[k])
        p = normal[k] + side[k] * conicity * creep[k, 1] / root
        force[k, 0] = -creep[k, 0]
        force[k, 1] = -lateral
        force[k, 2] = -p
        q_lat = -side[k] * lateral
        out[0, k] = p
        out[1, k] = q_lat
        out[2, k] = q_lat / p if p > 0 else np.nan
        out[3, k] = (static_loads[k] - p) / static_loads[k]


@njit(cache=True, error_model='numpy')
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model='numpy')
def floor_kinematics(q, qd, qdd, dofs, om, om_rate, rot, ground_acc, speed, gravity, height,
                     arms, out):
    """Car-body floor accelerations (:meth:`vehicle_fmu.outputs.FloorPoints.acceleration`)
    into ``out`` (np, 2): the CG acceleration in T

        a_cg = q̈ + 2vΩ×q̇ + v²(Ω'×p + Ω×(Ω×p) + Ω×e_x) + Rᵀa_g,   p = q + h·e_z,

    then a = a_cg + α×r + ω×(ω×r) at each arm r (``arms`` (np, 3) [m]) with ω = vΩ + θ̇,
    α = v²Ω' + θ̈, less Rᵀg and the level-track value g·e_z. ``dofs`` (6,) are the car
    body's x, y, z, roll, pitch, yaw coordinates, ``om``, ``om_rate`` (3,) and ``rot``
    (3, 3) its trajectory frame's Ω, Ω' and rotation, ``height`` its CG height [m]."""
    v = speed
    x = np.empty(3)
    xd = np.empty(3)
    xdd = np.empty(3)
    omega = np.empty(3)
    alpha = np.empty(3)
    for c in range(3):
        x[c] = q[dofs[c]]
        xd[c] = qd[dofs[c]]
        xdd[c] = qdd[dofs[c]]
        omega[c] = v * om[c] + qd[dofs[3 + c]]
        alpha[c] = v**2 * om_rate[c] + qdd[dofs[3 + c]]
    x[2] += height
    coriolis = _cross(om, xd)
    tangential = _cross(om_rate, x)
    om_x = _cross(om, x)
    centripetal = _cross(om, om_x)
    acc = np.empty(3)
    for c in range(3):
        rotated = rot[0, c] * ground_acc[0] + rot[1, c] * ground_acc[1] \
            + rot[2, c] * ground_acc[2]
        acc[c] = (xdd[c] + 2 * v * coriolis[c] + v**2 * (tangential[c] + centripetal[c])
                  + rotated + rot[2, c] * gravity)
    acc[1] += v**2 * om[2]
    acc[2] -= v**2 * om[1]
    for p in range(arms.shape[0]):
        arm = arms[p]
        turn = _cross(alpha, arm)
        whirl = _cross(omega, _cross(omega, arm))
        out[p, 0] = acc[1] + turn[1] + whirl[1]
        out[p, 1] = acc[2] + turn[2] + whirl[2] - gravity


#: :func:`bdf2_step`'s arguments after the per-call ones: those fixed by the end time and
#: step size (the frame-fixed loads and matrices of the instant, the frame-fixed part of the
#: Newton matrix, the car body's frame), then the constants of the model
INSTANT_ARGS = ("yaw_rate", "force0", "ground", "stiffness0", "damping0", "xq", "frame_rate",
                "inertia", "spin_momentum", "base_jac", "base_lower", "car_omega",
                "car_omega_rate", "car_rotation")
CONSTANT_ARGS = ("ind", "side", "conicity", "semi_spacing", "wheel_radius", "speed",
                 "rot_dof", "rot_body", "rot_axis", "pair_rows", "pair_cols", "pair_body",
                 "pair_i", "pair_j", "gap", "creep_v", "wheel_dofs", "creep_map_loc", "root",
                 "hertz", "hertz_stiffness", "size", "m_a", "m_b", "coef", "friction",
                 "t_rows", "t_cols", "t_vals", "t_row_start", "rail_map", "mass",
                 "normal_solve", "normal_of_x", "normal_scaled", "rigid", "weight",
                 "static_loads", "floor_dofs", "gravity", "car_height", "floor_arms",
                 "wheel_y", "wheel_roll", "wheel_y_loc", "wheel_roll_loc", "tilt",
                 "roll_lever")


@njit(cache=True, error_model='numpy')
def bdf2_step(q0, qd0, q_prev, qd_prev, qdd0, normal0, lost0, rail_u, rail_v, rail_a,
              rail_vx, rail_yaw, ground_acc, a1, a2, bh, t_new, tol, max_iter, factors,
              pivots, reuse, yaw_rate, force0, ground, stiffness0, damping0, xq, frame_rate,
              inertia, spin_momentum, base_jac, base_lower, car_omega, car_omega_rate,
              car_rotation, ind, side, conicity, semi_spacing, wheel_radius, speed, rot_dof,
              rot_body, rot_axis, pair_rows, pair_cols, pair_body, pair_i, pair_j, gap, creep_v,
              wheel_dofs, creep_map_loc, root, hertz, hertz_stiffness, size, m_a, m_b, coef,
              friction, t_rows, t_cols, t_vals, t_row_start, rail_map, mass, normal_solve,
              normal_of_x, normal_scaled, rigid, weight, static_loads, floor_dofs, gravity,
              car_height, floor_arms, wheel_y, wheel_roll, wheel_y_loc, wheel_roll_loc, tilt,
              roll_lever):
    """One step of ``VehicleModel.step`` with its end-of-step state and outputs.

    The arguments are positional, in three groups: those of the call (the start state's
    q, q̇, q_prev, q̇_prev, q̈ (n,), N (nw,) and contact-loss times (nw,); the end-of-step
    rail motion (nw, 2 each, then the rail's velocity along the track and its yaw, nw each)
    and ground acceleration (3,); the BDF2 coefficients a1, a2,
    β·h; the end time t_new [s]; the Newton tolerance and iteration limit; the factors,
    pivots and ``reuse`` of :func:`newton_step`), then :data:`INSTANT_ARGS` and
    :data:`CONSTANT_ARGS` (see :func:`bdf2_solve`, :func:`wheel_indices`,
    :func:`floor_kinematics`; ``floor_arms`` (0, 3) for a model without a car body).
    Newton's method starts from the q̈ and N given: without ``reuse`` the start state's, so
    that a step's result depends on its state and inputs only; with it, the solution of
    the earlier step whose factors are reused (the result then agrees with the former to
    the Newton tolerance).

    Returns
    -------
    ``(q, q̇, q̈, N, q_prev, q̇_prev, lost, lost_out, newly_lost, in_contact, force,
    indices, creepage, floor, iterations, increment)``: the end-of-step state's arrays
    (q_prev, q̇_prev copies of the start state's q, q̇; ``lost`` the contact-loss times with
    t_new where N ≤ 0 for the first time, ``lost_out`` a copy of it for the outputs,
    ``newly_lost`` whether any wheel lost contact in this step), ``in_contact`` N > 0,
    the forces on the rails (nw, 3) and P, Q, Q/P, ΔP/P_static (4, nw) of
    :func:`wheel_indices`, the creepages (nw, 3), the floor accelerations (np, 2), the
    Newton iterations (0: not converged) and the last increment [m].
    """
    q, qd, qdd, normal, creep, xi, iterations, increment = bdf2_solve(
        q0, qd0, q_prev, qd_prev, qdd0[ind], normal0, ind, a1, a2, bh, rail_u, rail_v,
        rail_a, rail_vx, rail_yaw, yaw_rate, side, conicity, semi_spacing, wheel_radius,
        speed, ground_acc, force0, ground, stiffness0, damping0, xq, frame_rate, inertia,
        spin_momentum, rot_dof, rot_body, rot_axis, pair_rows, pair_cols, pair_body, pair_i,
        pair_j, gap,
        creep_v, wheel_dofs, creep_map_loc, root, hertz, hertz_stiffness, size, m_a, m_b,
        coef, friction, t_rows, t_cols, t_vals, t_row_start, rail_map, mass, normal_solve,
        base_jac, base_lower, normal_of_x, normal_scaled, rigid, tol, max_iter, weight,
        wheel_y, wheel_roll, wheel_y_loc, wheel_roll_loc, tilt, roll_lever, factors, pivots,
        reuse)
    nw = normal.shape[0]
    lost = lost0.copy()
    in_contact = np.empty(nw, dtype=np.bool_)
    newly_lost = False
    for k in range(nw):
        if normal[k] <= 0.0 and np.isnan(lost[k]):
            lost[k] = t_new
            newly_lost = True
        in_contact[k] = normal[k] > 0.0
    force = np.empty((nw, 3))
    indices = np.empty((4, nw))
    wheel_indices(normal, creep, side, conicity, static_loads, q, wheel_roll, tilt, force,
                  indices)
    floor = np.empty((floor_arms.shape[0], 2))
    if floor_arms.shape[0] > 0:
        floor_kinematics(q, qd, qdd, floor_dofs, car_omega, car_omega_rate, car_rotation,
                         ground_acc, speed, gravity, car_height, floor_arms, floor)
    return (q, qd, qdd, normal, q0.copy(), qd0.copy(), lost, lost.copy(), newly_lost,
            in_contact, force, indices, xi, floor, iterations, increment)


@njit(cache=True, error_model='numpy')
def bdf2_step_into(rails, on_rails, force_out, floor_out, offset_out, wheelset_y, q0, qd0,
                   q_prev, qd_prev, qdd0, normal0, lost0, ground_acc, a1, a2, bh, t_new, tol,
                   max_iter, factors, pivots, reuse, yaw_rate, force0, ground, stiffness0,
                   damping0, xq, frame_rate, inertia, spin_momentum, base_jac, base_lower,
                   car_omega, car_omega_rate, car_rotation, ind, side, conicity, semi_spacing,
                   wheel_radius, speed, rot_dof, rot_body, rot_axis, pair_rows, pair_cols,
                   pair_body, pair_i, pair_j, gap, creep_v, wheel_dofs, creep_map_loc, root,
                   hertz, hertz_stiffness, size, m_a, m_b, coef, friction, t_rows, t_cols,
                   t_vals, t_row_start, rail_map, mass, normal_solve, normal_of_x,
                   normal_scaled, rigid, weight, static_loads, floor_dofs, gravity,
                   car_height, floor_arms, wheel_y, wheel_roll, wheel_y_loc, wheel_roll_loc,
                   tilt, roll_lever):
    """:func:`bdf2_step` with the rail motion read from packed rows and its outputs written
    into arrays the caller holds (an FMU slave's output buffers), the same values bit for
    bit.

    ``rails`` (nw, 8) holds the end-of-step rail motion under each wheel in the columns
    :data:`RAIL_COLUMNS`; the rows of the wheels without ``on_rails`` (nw,) are taken as
    zero (rigid track). Once the step has converged (iterations > 0), the forces on the
    rails go into ``force_out`` (nw, 3) [N], the floor accelerations into ``floor_out``
    (np, 2) [m/s²] and each wheelset's lateral position relative to the rails under its two
    wheels (``VehicleModel.wheelset_lateral_position``; ``wheelset_y`` the wheelsets'
    lateral coordinates) into ``offset_out`` (nws,) [m]; a step that does not converge
    writes nothing. The other arguments are those of :func:`bdf2_step` after its rail
    motion.

    Returns ``(q, q̇, q̈, N, q_prev, q̇_prev, lost, newly_lost, iterations, increment)`` as
    :func:`bdf2_step` does.
    """
    nw = rails.shape[0]
    rail_u = np.zeros((nw, 2))
    rail_v = np.zeros((nw, 2))
    rail_a = np.zeros((nw, 2))
    rail_vx = np.zeros(nw)
    rail_yaw = np.zeros(nw)
    for k in range(nw):
        if on_rails[k]:
            for c in range(2):
                rail_u[k, c] = rails[k, c]
                rail_v[k, c] = rails[k, 2 + c]
                rail_a[k, c] = rails[k, 4 + c]
            rail_vx[k] = rails[k, 6]
            rail_yaw[k] = rails[k, 7]
    (q, qd, qdd, normal, q_prev_out, qd_prev_out, lost, _, newly_lost, _, force, _, _, floor,
     iterations, increment) = bdf2_step(
        q0, qd0, q_prev, qd_prev, qdd0, normal0, lost0, rail_u, rail_v, rail_a, rail_vx,
        rail_yaw, ground_acc, a1, a2, bh, t_new, tol, max_iter, factors, pivots, reuse,
        yaw_rate, force0, ground, stiffness0, damping0, xq, frame_rate, inertia,
        spin_momentum, base_jac, base_lower, car_omega, car_omega_rate, car_rotation, ind,
        side, conicity, semi_spacing, wheel_radius, speed, rot_dof, rot_body, rot_axis,
        pair_rows, pair_cols, pair_body, pair_i, pair_j, gap, creep_v, wheel_dofs,
        creep_map_loc, root, hertz, hertz_stiffness, size, m_a, m_b, coef, friction, t_rows,
        t_cols, t_vals, t_row_start, rail_map, mass, normal_solve, normal_of_x,
        normal_scaled, rigid, weight, static_loads, floor_dofs, gravity, car_height,
        floor_arms, wheel_y, wheel_roll, wheel_y_loc, wheel_roll_loc, tilt, roll_lever)
    if iterations:
        for k in range(nw):
            for c in range(3):
                force_out[k, c] = force[k, c]
        for p in range(floor.shape[0]):
            floor_out[p, 0] = floor[p, 0]
            floor_out[p, 1] = floor[p, 1]
        for w in range(wheelset_y.shape[0]):  # _off_rails: y − (u_y,left + u_y,right)/2
            offset_out[w] = q[wheelset_y[w]] - 0.5 * (rail_u[2 * w, 0] + rail_u[2 * w + 1, 0])
    return (q, qd, qdd, normal, q_prev_out, qd_prev_out, lost, newly_lost, iterations,
            increment)


#: The columns of the rail motion :func:`bdf2_steps` takes, one row a wheel: u_y, u_z, v_y,
#: v_z, a_y, a_z (``rail_u``, ``rail_v``, ``rail_a`` of :func:`bdf2_step`), the rail's
#: velocity along the track v_x and its yaw θ
RAIL_COLUMNS = ("u_y", "u_z", "v_y", "v_z", "a_y", "a_z", "v_x", "yaw")


def typed_list(items: tuple) -> List:
    """A numba typed List of ``items``, a non-empty tuple of tuples of one type, built by
    two compiled functions of one item each (:func:`_list_of`, :func:`_appended`), whose
    types do not depend on the number of items: a batch of ten vehicles and one of a
    single vehicle load the same two (a function of the whole tuple was compiled, and
    loaded from the cache, once for each length: 67 ms of loading in the paper case's
    monolithic run, against about 30 for these). Each item crosses the dispatcher once
    (about 20 µs); numba's own ``List.append`` from Python compiles on first use."""
    if not items:
        raise ValueError("typed_list needs at least one item")
    out = _list_of(items[0])
    for item in items[1:]:
        _appended(out, item)
    return out


@njit(cache=True, error_model='numpy')
def _list_of(item):
    """A typed List holding ``item``."""
    out = List()
    out.append(item)
    return out


@njit(cache=True, error_model='numpy')
def _appended(items, item):
    """``item`` appended to the typed List ``items`` (in place)."""
    items.append(item)


@njit(cache=True, error_model='numpy')
def bdf2_steps(stepped, q0, qd0, q_prev, qd_prev, qdd0, normal0, lost0, rails, ground_acc,
               a1, a2, bh, t_new, tol, max_iter, instants, constants, previous, factors,
               pivots, warm):
    """:func:`bdf2_step` of several vehicles in one call, each with the same arguments and so
    the same result, bit for bit, as its own call (one after the other: numba's parallel
    loop gains a little here, but does not pass a failed step's exception on reliably, and
    with the GNU OpenMP layer it cannot run in a process forked after it has run;
    ``docs/performance.md``).

    Vehicle m's start state is row m of ``q0``, ``qd0``, ``q_prev``, ``qd_prev``, ``qdd0``
    (nv, n), ``normal0``, ``lost0`` (nv, nw); its end-of-step rail motion rows
    ``m·nw … m·nw + nw − 1`` of ``rails`` (nv·nw, 8; columns :data:`RAIL_COLUMNS`); ``a1``,
    ``a2``, ``bh``, ``t_new`` (nv,) its BDF2 coefficients and end time; ``instants[m]`` and
    ``constants[m]`` its :data:`INSTANT_ARGS` and :data:`CONSTANT_ARGS` (typed Lists of
    tuples, :func:`typed_list`). Only the vehicles with ``stepped[m]`` are stepped; the
    others' rows are copied from ``previous``, the outputs of an earlier call (any arrays of
    the output shapes when every vehicle is stepped). ``factors`` (nv, nx + nw, nx + nw)
    and ``pivots`` (nv, nx + nw) hold each vehicle's Newton factors (:func:`newton_step`),
    written as they are formed; a vehicle with ``warm[m]`` starts from its row of
    ``previous`` and the factors it holds (an earlier call of the same start states and
    step), agreeing with its own call to the Newton tolerance instead of bit for bit.

    Returns the stacked outputs of :func:`bdf2_step` without the start state's copies:
    ``(q, q̇, q̈, N, lost, lost_out, newly_lost, in_contact, force, indices, creepage,
    floor, iterations, increment)``, with a leading vehicle axis (nv, ...).
    """
    nw = normal0.shape[1]
    p_q, p_qd, p_qdd, p_n, p_lost, p_lost_out, p_newly, p_contact, p_force, p_ind, \
        p_xi, p_floor, p_it, p_inc = previous
    q = p_q.copy()
    qd = p_qd.copy()
    qdd = p_qdd.copy()
    normal = p_n.copy()
    lost = p_lost.copy()
    lost_out = p_lost_out.copy()
    newly = p_newly.copy()
    in_contact = p_contact.copy()
    force = p_force.copy()
    indices = p_ind.copy()
    creepage = p_xi.copy()
    floor = p_floor.copy()
    iterations = p_it.copy()
    increment = p_inc.copy()
    for m in np.flatnonzero(stepped):
        r0 = m * nw
        rail_u = np.ascontiguousarray(rails[r0:r0 + nw, 0:2])
        rail_v = np.ascontiguousarray(rails[r0:r0 + nw, 2:4])
        rail_a = np.ascontiguousarray(rails[r0:r0 + nw, 4:6])
        rail_vx = np.ascontiguousarray(rails[r0:r0 + nw, 6])
        rail_yaw = np.ascontiguousarray(rails[r0:r0 + nw, 7])
        w = warm[m]
        out = bdf2_step(q0[m], qd0[m], q_prev[m], qd_prev[m], p_qdd[m] if w else qdd0[m],
                        p_n[m] if w else normal0[m], lost0[m],
                        rail_u, rail_v, rail_a, rail_vx, rail_yaw, ground_acc, a1[m], a2[m],
                        bh[m], t_new[m], tol, max_iter, factors[m], pivots[m], w,
                        *instants[m], *constants[m])
        q[m] = out[0]
        qd[m] = out[1]
        qdd[m] = out[2]
        normal[m] = out[3]
        lost[m] = out[6]
        lost_out[m] = out[7]
        newly[m] = out[8]
        in_contact[m] = out[9]
        force[m] = out[10]
        indices[m] = out[11]
        creepage[m] = out[12]
        floor[m] = out[13]
        iterations[m] = out[14]
        increment[m] = out[15]
    return (q, qd, qdd, normal, lost, lost_out, newly, in_contact, force, indices, creepage,
            floor, iterations, increment)
