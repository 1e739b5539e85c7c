"""The bridge model: matrices, time stepping, contact-point kinematics and monitoring.

Formulation: relative displacements u (with respect to the rigidly moving ground) on the
independent dofs q of :mod:`bridge_fmu.mesh`; uniform ground acceleration a_g enters as the
load F = −Tᵀ·M·δ·a_g. Contact forces act on the rails, components in the track frame T of the
point's track. Time integration is Newmark average acceleration (:mod:`bridge_fmu.newmark`),
with end-of-step forces and ground acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from bridge_fmu.assembly import assemble_full, ground_influence, reduce, traffic_mass
from bridge_fmu.damping import DEFAULT_DAMPING, RayleighDamping
from bridge_fmu.deck_interpolation import DeckInterpolation
from bridge_fmu.mesh import BridgeMesh, build_mesh
from bridge_fmu.modal import DIRECTIONS, ModalResult, eigen_solve, energy_fractions
from bridge_fmu.newmark import (
    GAMMA,
    FullIntegrator,
    ModalIntegrator,
    NewmarkCoefficients,
    immutable,
    packed_compliance,
)
from bridge_fmu.parameters import BridgeParameters
from bridge_fmu.rail_kernel import rail_load, rail_motion, row_pair_products
from bridge_fmu.rail_operator import RailOperator, RailOperatorCache
from bridge_fmu.step_kernel import (
    FINITE,
    NONFINITE_DISPLACEMENTS,
    NONFINITE_LOADS,
    NONFINITE_RAILS,
    full_step,
    read_only,
)
from vehicle_fmu.contact_data import ContactPoints, RailKinematics

__all__ = ["BridgeModel", "BridgeState", "BridgeStepError", "PreparedStep", "RailOperator"]

_RAIL_VALUES = 8
"""Values of the packed rail motion per point (:meth:`BridgeModel.step_packed`)."""


class BridgeStepError(RuntimeError):
    """A bridge step produced a non-finite result; names the time and the quantity."""

    def __init__(self, time: float, quantity: str) -> None:
        self.time = time
        self.quantity = quantity
        super().__init__(f"bridge step to t = {time:.6g} s gave non-finite {quantity}")

    def __reduce__(self) -> tuple:
        # rebuilt from its own arguments (the default passes the message to __init__), so
        # that it crosses process boundaries
        return type(self), (self.time, self.quantity)


@dataclass(frozen=True)
class BridgeState:
    """State of the bridge at time t.

    Attributes
    ----------
    t
        Time [s].
    u, v, a
        Relative displacement, velocity, acceleration: independent nodal dofs [m, rad]
        (``full`` integrator) or modal coordinates [kg^½·m] (``modal``), shape (n,).
    """

    t: float
    u: NDArray
    v: NDArray
    a: NDArray


def _floats(x: NDArray) -> NDArray:
    """x as a C-contiguous float array (no copy when it is one)."""
    return np.ascontiguousarray(x, dtype=float)


_NONFINITE = {NONFINITE_LOADS: "loads (forces or ground acceleration)",
              NONFINITE_DISPLACEMENTS: "displacements",
              NONFINITE_RAILS: "rail motion (a contact point's speed)"}
"""What :class:`BridgeStepError` names for each status of
:func:`~bridge_fmu.step_kernel.full_step`."""


def _frozen_state(t: float, u: NDArray, v: NDArray, a: NDArray) -> BridgeState:
    """A state whose arrays own their data and are read-only, so that their identity names
    the state (the integrator keys the force-independent terms of a step on it)."""
    arrays = [x if x.base is None else x.copy() for x in (u, v, a)]
    for x in arrays:
        x.flags.writeable = False
    return BridgeState(t, *arrays)


def _step_key(h: float, t1: float, points: ContactPoints, ground_acc: NDArray | None
              ) -> tuple:
    """What a prepared step depends on besides its start state, by value."""
    acc = None if ground_acc is None else np.asarray(ground_acc, float)
    acc = None if acc is None else (acc.shape, acc.tobytes())
    return (float(h), float(t1), acc, b"".join(
        np.ascontiguousarray(x).tobytes()
        for x in (points.track, points.s, points.v, points.y, points.active)))


def _end_time(state: BridgeState, h: float, t_end: float | None) -> float:
    """The end time [s] of a step of size ``h`` from ``state``: ``t_end`` when the caller
    keeps an integer time grid, else ``state.t + h``; ValueError unless h > 0."""
    if not h > 0:
        raise ValueError(f"step size must be positive, got {h!r}")
    return state.t + h if t_end is None else float(t_end)


def _check_force_shape(n: int, forces: NDArray) -> None:
    if np.shape(forces) != (n, 3):
        raise ValueError(f"forces must have shape ({n}, 3), got {np.shape(forces)}")


class PreparedStep:
    """One step of the full bridge model with everything but the contact forces formed
    (:meth:`BridgeModel.prepare_step`): the arguments of the compiled step
    (:func:`bridge_fmu.step_kernel.full_step`) other than the forces."""

    __slots__ = ("_active", "_n", "_operator", "_rest", "t_end")

    def __init__(self, t_end: float, operator: tuple[NDArray, NDArray, NDArray],
                 active: NDArray, rest: tuple, n: int) -> None:
        self.t_end = t_end
        self._operator, self._active, self._rest, self._n = operator, active, rest, n

    def run(self, forces: NDArray) -> tuple[BridgeState, tuple[NDArray, ...], NDArray]:
        """The step with end-of-step ``forces`` (n, 3) on the rails [N] (T components):
        the end state, the rail motion's arrays (u, v, a, v_x, θ) and their packed form
        (n, 8). Raises :class:`BridgeStepError` for non-finite loads or results, ValueError
        for forces of another shape."""
        _check_force_shape(self._n, forces)
        status, u, v, a, rail, packed = full_step(*self._operator, read_only(forces),
                                                  self._active, *self._rest)
        if status != FINITE:
            raise BridgeStepError(self.t_end, _NONFINITE[status])
        return _frozen_state(self.t_end, u, v, a), rail, packed


class BridgeModel:
    """Finite-element model of a railway bridge with moving contact points.

    Parameters
    ----------
    params
        Bridge data.
    integrator
        ``"full"`` (sparse Newmark on all dofs) or ``"modal"`` (Newmark on the modes).
    n_modes, cutoff_hz
        Modal basis of the ``modal`` integrator: the first ``n_modes`` modes, and/or those
        below ``cutoff_hz`` [Hz]; default 50 modes.
    ec8_traffic_mass
        Add the EC8 quasi-permanent traffic mass ψ₂·Q_k/g on the loaded tracks.
    damping
        Rayleigh damping, or None for an undamped structure.
    azimuth0
        Overrides ``params.azimuth0``: heading of the deck axis at its start, clockwise from
        North [rad]; it decides how the E–W and N–S ground components act on the bridge.

    The model is immutable after construction: stepping never changes it (it caches
    factorisations and contact-point interpolations, which do not alter results).
    """

    def __init__(
        self,
        params: BridgeParameters,
        integrator: str = "full",
        n_modes: int | None = None,
        cutoff_hz: float | None = None,
        ec8_traffic_mass: bool = False,
        damping: RayleighDamping | None = DEFAULT_DAMPING,
        azimuth0: float | None = None,
    ) -> None:
        if integrator not in ("full", "modal"):
            raise ValueError(f"integrator must be 'full' or 'modal', got {integrator!r}")
        if azimuth0 is not None:
            params = replace(params, azimuth0=float(azimuth0))
        self.params = params
        self.integrator_name = integrator
        self.ec8_traffic_mass = bool(ec8_traffic_mass)
        self.damping_model = damping
        self.mesh: BridgeMesh = build_mesh(params)
        self._interp = DeckInterpolation(self.mesh)
        k_full, m_full = assemble_full(self.mesh)
        if ec8_traffic_mass and params.traffic_tracks:
            m_full = m_full + traffic_mass(
                self.mesh, params.traffic_mass_per_track, params.traffic_tracks
            )
        self._mass_full = m_full
        self.stiffness = reduce(self.mesh, k_full)
        self.mass = reduce(self.mesh, m_full)
        self._ground_load, self.total_mass = ground_influence(self.mesh, m_full)
        alpha, beta = damping.coefficients() if damping is not None else (0.0, 0.0)
        self.rayleigh = (alpha, beta)
        self.damping = (alpha * self.mass + beta * self.stiffness).tocsc()
        self._deck_axis_cache: dict[bytes, tuple[NDArray, NDArray]] = {}
        self._midpoint_rows: sp.csr_matrix | None = None
        self._ground_kept: tuple[bytes, NDArray] | None = None
        self._no_ground = np.zeros(self.stiffness.shape[0])
        """The ground term of a step without a ground acceleration."""
        self._last_prepared: tuple | None = None
        """(start state, key, PreparedStep) of the last step prepared (:meth:`_prepared`)."""
        self._operator = RailOperatorCache(self._interp, self.mesh.transformation,
                                           params.length)
        if integrator == "full":
            self._integrator = FullIntegrator(self.stiffness, self.mass, self.damping)
            self._basis = None
        else:
            if n_modes is None and cutoff_hz is None:
                n_modes = 50
            omega, shapes = eigen_solve(self.stiffness, self.mass, n_modes, cutoff_hz)
            self._basis = shapes
            self._integrator = ModalIntegrator(omega, alpha + beta * omega**2)
            self._basis_ground = shapes.T @ self._ground_load

    # -- sizes and states -----------------------------------------------------------------
    @property
    def n_dofs(self) -> int:
        """Number of independent nodal dofs."""
        return self.stiffness.shape[0]

    @property
    def n_states(self) -> int:
        """Length of the state vectors (nodal dofs or modes)."""
        return self.n_dofs if self._basis is None else self._basis.shape[1]

    @property
    def modal_shapes(self) -> NDArray | None:
        """Mass-normalised mode shapes of the modal basis, (n_dofs, n_modes) (None for the
        full integrator); nodal dofs are ``modal_shapes @ state.u``."""
        return self._basis

    @property
    def modal_frequencies_hz(self) -> NDArray | None:
        """Frequencies of the modal basis [Hz] (None for the full integrator)."""
        if self._basis is None:
            return None
        return self._integrator.omega / (2 * math.pi)

    def initial_state(
        self,
        points: ContactPoints | None = None,
        forces: NDArray | None = None,
        ground_acc: NDArray | None = None,
    ) -> BridgeState:
        """The bridge at rest at t = 0, undeformed, with the acceleration consistent with
        the given initial loads (zero without them)."""
        n = self.n_states
        zero = np.zeros(n)
        if points is None and ground_acc is None:
            return _frozen_state(0.0, zero, zero.copy(), zero.copy())
        load = self._load(points, forces, ground_acc)
        return _frozen_state(0.0, zero, zero.copy(),
                             self._integrator.initial_acceleration(load))

    # -- loads and kinematics --------------------------------------------------------------
    def rail_operator(self, points: ContactPoints) -> RailOperator:
        """The interpolation matrices of a set of contact points (cached per point set), for
        solvers that assemble the coupled system themselves."""
        return self._operator(points)

    @staticmethod
    def _check_forces(points: ContactPoints, forces: NDArray) -> None:
        _check_force_shape(len(points), forces)

    def nodal_load(self, points: ContactPoints, forces: NDArray) -> NDArray:
        """Consistent load on the independent dofs of forces on the rails.

        Parameters
        ----------
        points
            Contact points; inactive ones carry no load.
        forces
            Forces on the rails at the points, components (x_T, y_T, z_T) [N], shape (n, 3).

        Returns
        -------
        ndarray, shape (n_dofs,)
            Generalised forces [N, N·m] (moments from the eccentricity and height included).
        """
        self._check_forces(points, forces)
        return self._nodal_load(self._operator(points), points, forces)

    def _nodal_load(self, op: RailOperator, points: ContactPoints, forces: NDArray) -> NDArray:
        """:meth:`nodal_load` with the points' operator ``op`` (forces checked)."""
        forces = np.where(points.active[:, None], np.asarray(forces, float), 0.0)
        return rail_load(op.indptr, op.indices, op.data, forces.ravel(), self.n_dofs)

    def rail_displacement(self, points: ContactPoints, q: NDArray) -> NDArray:
        """Displacement of the rail head at the points for nodal dofs q.

        Returns
        -------
        ndarray, shape (n, 3)
            Components (x_T, y_T, z_T) [m]; zeros at inactive points.
        """
        return (self._operator(points).n0 @ q).reshape(-1, 3)

    def rail_kinematics(
        self, points: ContactPoints, q: NDArray, qdot: NDArray, qddot: NDArray
    ) -> RailKinematics:
        """Rail motion at the points following each point, from nodal dofs and rates.

        u = N·q, v = N·q̇ + ṡ·N'·q, a = N·q̈ + 2ṡ·N'·q̇ + ṡ²·N''·q with N' = ∂N/∂s (ṡ
        constant over the step; ``points.v`` is ṡ), components (y_T, z_T); the rail
        material's velocity along the track, the x_T component of N·q̇; and the rail's yaw,
        the y_T component of N'·q. The sums of the sparse product ``op.stacked @ [q, q̇, q̈]``
        (:mod:`bridge_fmu.rail_kernel`).
        """
        return self._rail_motion(self._operator(points), points, q, qdot, qddot)

    @staticmethod
    def _rail_motion(op: RailOperator, points: ContactPoints, q: NDArray, qdot: NDArray,
                     qddot: NDArray) -> RailKinematics:
        """:meth:`rail_kinematics` with the points' operator ``op``."""
        u, v, a, vx, yaw = rail_motion(op.indptr, op.indices, op.data, _floats(q),
                                       _floats(qdot), _floats(qddot), points.v)
        return RailKinematics.trusted(u, v, a, vx, yaw)

    def _load(
        self, points: ContactPoints | None, forces: NDArray | None, ground_acc: NDArray | None
    ) -> NDArray:
        """End-of-step load in the integrator's coordinates."""
        load = np.zeros(self.n_dofs)
        if points is not None and len(points):
            load = load + self.nodal_load(points, np.zeros((len(points), 3)) if forces is None
                                          else forces)
        if self._basis is None:
            if ground_acc is not None:
                load = load - self._ground_term(ground_acc)
            return load
        modal = self._basis.T @ load
        if ground_acc is not None:
            modal = modal - self._basis_ground @ np.asarray(ground_acc, float)
        return modal

    # -- time stepping -----------------------------------------------------------------------
    def nodal(self, x: NDArray) -> NDArray:
        """Nodal dofs of a state vector (identity for the full integrator)."""
        return x if self._basis is None else self._basis @ x

    def step(
        self,
        state: BridgeState,
        h: float,
        points: ContactPoints,
        forces: NDArray,
        ground_acc: NDArray,
        t_end: float | None = None,
    ) -> tuple[BridgeState, RailKinematics]:
        """One Newmark step from ``state.t`` to ``state.t + h``.

        Parameters
        ----------
        state
            State at the start of the step.
        h
            Step size [s], > 0.
        points
            Contact points at the END of the step.
        forces
            End-of-step forces on the rails, components in T [N], shape (n, 3).
        ground_acc
            End-of-step ground acceleration (east, north, up) [m/s²], shape (3,).
        t_end
            Time of the end of the step when the caller keeps an integer time grid
            (default ``state.t + h``).

        Returns
        -------
        state : BridgeState
            End-of-step state.
        rail : RailKinematics
            Rail motion at ``points`` at the end of the step (zeros at inactive points).

        Raises
        ------
        ValueError
            Bad shapes, unknown tracks, active points off the deck, h ≤ 0.
        BridgeStepError
            Non-finite loads or results (a non-finite contact-point speed makes the rail
            velocities and accelerations so).
        """
        t1 = _end_time(state, h, t_end)
        if self._compiled_step(points, forces):
            new, (u, v, a, vx, yaw), _ = self._full_step(state, h, points, forces,
                                                         ground_acc, t1)
            return new, RailKinematics.trusted(u, v, a, vx, yaw)
        load = self._load(points, forces, ground_acc)
        if not np.isfinite(load).all():
            raise BridgeStepError(t1, "loads (forces or ground acceleration)")
        u, v, a = self._integrator.step(state.u, state.v, state.a, load, h)
        if not np.isfinite(u).all():
            raise BridgeStepError(t1, "displacements")
        new = _frozen_state(t1, u, v, a)
        rail = self.rail_kinematics(points, self.nodal(u), self.nodal(v), self.nodal(a))
        if not (np.isfinite(rail.v).all() and np.isfinite(rail.a).all()):  # u, vx, yaw: from u, v
            raise BridgeStepError(t1, "rail motion (a contact point's speed)")
        return new, rail

    def step_packed(self, state: BridgeState, h: float, points: ContactPoints,
                    forces: NDArray, ground_acc: NDArray, t_end: float | None = None
                    ) -> tuple[BridgeState, NDArray]:
        """:meth:`step` with the rail motion as one array (n, 8): per point u_y, u_z, v_y,
        v_z, a_y, a_z, v_x, θ (:meth:`RailKinematics.packed`), zero at the inactive points
        (the same values, bit for bit). Raises as :meth:`step`."""
        t1 = _end_time(state, h, t_end)
        if self._compiled_step(points, forces):
            new, _, packed = self._full_step(state, h, points, forces, ground_acc, t1)
            return new, packed
        new, rail = self.step(state, h, points, forces, ground_acc, t_end)
        return new, np.where(points.active[:, None], rail.packed(), 0.0)

    def _compiled_step(self, points: ContactPoints, forces: NDArray | None) -> bool:
        """Whether a step with these points and forces is :meth:`_full_step`'s: the full
        integrator, contact points, forces."""
        return forces is not None and self._compiled_points(points)

    def _compiled_points(self, points: ContactPoints) -> bool:
        """Whether a step at these points with forces is one compiled call: the full
        integrator and at least one contact point."""
        return self._basis is None and len(points) > 0

    def _full_step(self, state: BridgeState, h: float, points: ContactPoints,
                   forces: NDArray, ground_acc: NDArray | None, t1: float
                   ) -> tuple[BridgeState, tuple[NDArray, ...], NDArray]:
        """A step of the full integrator at active ``points`` in one compiled call
        (:func:`bridge_fmu.step_kernel.full_step`): the end state, the rail motion's arrays
        and their packed form; raises :class:`BridgeStepError` where :meth:`step`'s
        checks would."""
        self._check_forces(points, forces)
        return self._prepared(state, h, points, ground_acc, t1).run(forces)

    def _prepared(self, state: BridgeState, h: float, points: ContactPoints,
                  ground_acc: NDArray | None, t1: float) -> PreparedStep:
        """The :class:`PreparedStep` of these arguments: the last one again when they are
        the same (a coupled step's iterations: the bridge rolled back to the same frozen
        state, the same points, ground acceleration, step size and end time). A state is
        the same when it is the same object with read-only arrays owning their data, as
        :func:`_frozen_state` makes them (an owner that writes into such arrays after all
        is not covered, as for the integrator's kept start terms)."""
        key = _step_key(h, t1, points, ground_acc)
        kept = self._last_prepared
        if (kept is not None and kept[0] is state and kept[1] == key
                and all(immutable(x) for x in (state.u, state.v, state.a))):
            return kept[2]
        prepared = self._prepare_anew(state, h, points, ground_acc, t1)
        self._last_prepared = (state, key, prepared)
        return prepared

    def _prepare_anew(self, state: BridgeState, h: float, points: ContactPoints,
                      ground_acc: NDArray | None, t1: float) -> PreparedStep:
        op = self._operator(points)
        ground = self._ground_term(ground_acc)
        if not isinstance(ground, np.ndarray):
            ground = self._no_ground
        integrator = self._integrator
        start = integrator.start(state.u, state.v, state.a, h)  # checks the states' shapes
        return PreparedStep(  # the points' flags and speeds copied: kept for later calls
            t1, (op.indptr, op.indices, op.data), read_only(np.array(points.active, bool)),
            (read_only(ground), start.mass_term, start.damping_term, start.velocity_term,
             start.acceleration_term, start.rate_term, read_only(state.u),
             read_only(state.v), float(NewmarkCoefficients(h).a0), float(h), GAMMA,
             integrator.solver(h).factors, read_only(np.array(points.v, float))), len(points))

    def prepare_step(self, state: BridgeState, h: float, points: ContactPoints,
                     ground_acc: NDArray, t_end: float | None = None) -> PreparedStep | None:
        """:meth:`step_packed` from ``state`` over ``h`` [s] at ``points`` under
        ``ground_acc`` with the force-independent work done once, for a caller that tries
        several forces (a contact solve's iterates): ``prepare_step(...).run(forces)``
        returns what ``step_packed(state, h, points, forces, ground_acc, t_end)`` does, bit
        for bit, and raises as it does. ``None`` where :meth:`step_packed` does not take one
        compiled call (the modal integrator, no contact points): call it then. Raises
        ValueError as :meth:`step` for a bad step size, points or ground acceleration."""
        t1 = _end_time(state, h, t_end)
        if not self._compiled_points(points):
            return None
        return self._prepared(state, h, points, ground_acc, t1)

    def _ground_term(self, ground_acc: NDArray | None) -> NDArray | float:
        """M·δ·a_g on the independent dofs (0.0 without a ground acceleration), the last
        one kept: the iterations of a coupled step share their ground acceleration."""
        if ground_acc is None:
            return 0.0
        acc = np.asarray(ground_acc, float)
        if acc.shape != (3,):
            raise ValueError(f"ground acceleration must have shape (3,), got {acc.shape}")
        key = acc.tobytes()
        kept = self._ground_kept
        if kept is None or kept[0] != key:
            kept = self._ground_kept = (key, self._ground_load @ acc)
        return kept[1]

    def rail_compliance(
        self, state: BridgeState, h: float, points: ContactPoints, derivatives: bool = False
    ) -> NDArray | tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        """Derivative of the end-of-step rail motion with respect to end-of-step forces.

        The step is linear in the forces, so this is exact (independent of ``state``).

        Returns
        -------
        ndarray, shape (2n, 3n)
            ∂u_rail/∂F [m/N]: row 2i + c is component c ∈ (y_T, z_T) of point i, column
            3i' + k is force component k ∈ (x_T, y_T, z_T) at point i'. With
            ``derivatives`` the tuple (∂u/∂F, ∂v/∂F, ∂a/∂F) of such arrays, then ∂v_x/∂F
            [m/(N·s)] of the velocity along the track and ∂θ/∂F [rad/N] of the rail's yaw
            (:attr:`RailKinematics.vx`, :attr:`RailKinematics.yaw`), shape (n, 3n) each.
        """
        del state
        n = len(points)
        packed = self.packed_rail_compliance(h, points).reshape(n, _RAIL_VALUES, 3 * n)
        d0 = packed[:, 0:2].reshape(2 * n, 3 * n)
        if not derivatives:
            return d0
        return (d0, packed[:, 2:4].reshape(2 * n, 3 * n), packed[:, 4:6].reshape(2 * n, 3 * n),
                packed[:, 6], packed[:, 7])

    def packed_rail_compliance(self, h: float, points: ContactPoints) -> NDArray:
        """Derivative of :meth:`step_packed`'s rail motion with respect to its forces, the
        step over ``h`` [s] at ``points``: shape (8n, 3n), row 8i + j value j of point i in
        the packed order (u_y, u_z, v_y, v_z, a_y, a_z, v_x, θ; m, m/s, m/s², m/s, rad),
        column 3i' + k force component k ∈ (x_T, y_T, z_T) at point i' [per N]. Rows and
        columns of the inactive points are zero. Exact: the step is linear in the forces.

        With N, ∂N/∂s and ∂²N/∂s² of the points (:class:`RailOperator`) and the step's
        ∂u₁/∂F: ∂u/∂F = N·∂u₁/∂F·Nᵀ, the velocity a₁·∂u/∂F + v·∂N/∂s·∂u₁/∂F·Nᵀ, the
        acceleration a₀·∂u/∂F + 2·v·a₁·∂N/∂s·(…) + v²·∂²N/∂s²·(…), ∂v_x/∂F = a₁·∂u_x/∂F
        (q̇ of the Newmark step depends on the end-of-step load through a₁·∂q/∂F only) and
        the yaw ∂θ/∂F that of the lateral row of ∂N/∂s.
        """
        op = self._operator(points)
        n = len(points)
        coef = NewmarkCoefficients(h)
        active = np.flatnonzero(np.asarray(points.active, bool))
        # the active points' rows; the operator's rows of the others are empty, so their
        # rows and columns of the compliance are zero
        rows = (3 * active[:, None] + np.arange(3)).ravel()
        if self._basis is None:
            n0, n1, n2 = self._integrator.operator_compliance(h, op.indptr, op.indices,
                                                              op.data, rows)
        else:
            # rail rows on the modes: (N·Φ)·diag(gain)·(N·Φ)ᵀ, no nodal-size products
            g = self._integrator.gain(h)
            every = len(rows) == 3 * n
            on = [m @ self._basis if every else (m @ self._basis)[rows]
                  for m in (op.n0, op.d1, op.d2)]
            load_modal = on[0].T * g[:, None]
            n0, n1, n2 = (m @ load_modal for m in on)
        speed = np.ascontiguousarray(np.asarray(points.v, float)[active])
        return packed_compliance(np.ascontiguousarray(n0), np.ascontiguousarray(n1),
                                 np.ascontiguousarray(n2), active, speed, float(coef.a0),
                                 float(coef.a1), n)

    def static_displacement(
        self,
        points: ContactPoints | None = None,
        forces: NDArray | None = None,
        ground_acc: NDArray | None = None,
    ) -> NDArray:
        """Static nodal displacement K⁻¹·F under rail forces and a constant ground
        acceleration (its quasi-static inertia load −M·δ·a_g), shape (n_dofs,)."""
        load = np.zeros(self.n_dofs)
        if points is not None:
            load = load + self.nodal_load(points, forces)
        if ground_acc is not None:
            load = load - self._ground_load @ np.asarray(ground_acc, float)
        return spla.spsolve(self.stiffness, load)

    def ground_load(self, ground_acc: NDArray) -> NDArray:
        """Seismic load −Tᵀ·M·δ·a_g on the independent dofs [N, N·m] for a ground
        acceleration (east, north, up) [m/s²]."""
        return -self._ground_load @ np.asarray(ground_acc, float)

    # -- modes ---------------------------------------------------------------------------------
    def modes(self, n: int = 10) -> ModalResult:
        """The first n modes of the model (with its traffic mass option)."""
        omega, shapes = eigen_solve(self.stiffness, self.mass, n)
        gamma = shapes.T @ self._ground_load
        full = self.mesh.transformation @ shapes
        energy = energy_fractions(full, self._mass_full, self.mesh.node_frames)
        return ModalResult(
            frequencies_hz=omega / (2 * math.pi),
            shapes=shapes,
            participation=gamma,
            effective_mass_ratio=gamma**2 / self.total_mass[None, :],
            energy_fraction=energy,
            directions=tuple(DIRECTIONS[i] for i in np.argmax(energy, axis=1)),
        )

    # -- monitoring ----------------------------------------------------------------------------
    @property
    def midpoint_sigma(self) -> float:
        """Arc length of the deck midpoint [m]."""
        return 0.5 * self.params.length

    def deck_displacement(self, state: BridgeState | NDArray, sigma: NDArray) -> NDArray:
        """Displacement of the deck axis (centroid) at arc lengths σ [m].

        Returns
        -------
        ndarray, shape (n, 3)
            (longitudinal along the tangent, radial positive away from the curve centre,
            vertical positive up) [m]. On a straight deck "radial" is to the right.
        """
        q = self.nodal(state.u if isinstance(state, BridgeState) else np.asarray(state))
        d = (self._deck_axis(np.asarray(sigma, float)) @ q).reshape(-1, 3)
        outward = -1.0 if not self.params.radius < 0 else 1.0
        return np.column_stack([d[:, 0], outward * d[:, 1], d[:, 2]])

    def _deck_axis(self, sigma: NDArray) -> sp.csr_matrix:
        """Deck-axis interpolation at σ on the independent dofs, sparse (3n, n_dofs): the
        element interpolation (n, 3, 12) times the rows of T of each element's dofs. Cached
        per σ (monitors ask for the same points every step)."""
        key = np.ascontiguousarray(sigma).tobytes()
        hit = self._deck_axis_cache.get(key)
        if hit is None:
            b, elem = self._interp.deck_axis_matrices(sigma)
            dofs = self._interp.element_dofs(elem)
            t = self.mesh.transformation.tocsr()
            hit = sp.vstack([sp.csr_matrix(b[i]) @ t[dofs[i]] for i in range(len(b))],
                            format="csr")
            if len(self._deck_axis_cache) > 16:
                self._deck_axis_cache.clear()
            self._deck_axis_cache[key] = hit
        return hit

    def midpoint_motion(self, state: BridgeState) -> tuple[float, float, float, float]:
        """Vertical and radial displacement [m] and acceleration [m/s²] of the deck axis at
        mid-length, (u_z, u_r, a_z, a_r); radial positive away from the curve centre.

        The same values as :meth:`deck_displacement` of ``state`` and of ``state.a`` at
        :attr:`midpoint_sigma`, bit for bit, from one compiled product with the deck-axis rows
        (:func:`bridge_fmu.rail_kernel.row_pair_products`).
        """
        rows = self._midpoint_rows
        if rows is None:
            rows = self._midpoint_rows = self._deck_axis(np.array([self.midpoint_sigma]))
        d = row_pair_products(rows.indptr, rows.indices, rows.data, _floats(self.nodal(state.u)),
                              _floats(self.nodal(state.a)))
        outward = -1.0 if not self.params.radius < 0 else 1.0
        return float(d[2, 0]), float(outward * d[1, 0]), float(d[2, 1]), \
            float(outward * d[1, 1])

    def midpoint_displacement(self, state: BridgeState | NDArray) -> tuple[float, float]:
        """(vertical, radial) displacement of the deck axis at mid-length [m]; radial positive
        away from the curve centre."""
        d = self.deck_displacement(state, np.array([self.midpoint_sigma]))[0]
        return float(d[2]), float(d[1])
