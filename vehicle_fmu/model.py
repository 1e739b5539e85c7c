"""The multibody railway vehicle on a curved, canted track: equations of motion and stepping.

Equations (paper eqs. 3–7, see :mod:`vehicle_fmu.inertia`, :mod:`vehicle_fmu.suspension`,
:mod:`vehicle_fmu.contact`): M·q̈ = F(q, q̇, t) + Gᵀ·N with the trajectory-frame inertial,
gravity and seismic loads, the suspension, the creep forces, and the normal forces N. The
running coordinate is prescribed: the vehicle's front end is at s(t) = s_front0 + v·t and body i
at s(t) − d_i.

Rigid contact ("rigid"): the 2 constraints per wheelset g = 0 fix its vertical displacement
and roll from its lateral displacement and the rail motion; the remaining coordinates are
integrated (q = T·q_ind + e(u), q̇ = T·q̇_ind + e(v), q̈ = T·q̈_ind + e(a)) and N are the
Lagrange multipliers N = (G M⁻¹Gᵀ)⁻¹ G (q̈ − M⁻¹F) of zero relative normal acceleration.
Elastic contact ("hertz"): N = C_H·max(−g, 0)^1.5 over all coordinates.

Time integration: BDF2 (variable step, backward Euler on a step without history), applied to
the first-order form of the independent coordinates, with the end-of-step inputs: A- and
L-stable, so the stiff creep damping (time constants of milliseconds, far shorter with scaled
creep) and the Hertz contact are damped at any step, second-order accurate. Each step solves
the residual in the end-of-step accelerations (with rigid contact together with the normal
forces) by Newton's method with an analytic Jacobian: suspension, inertial and gyroscopic
terms exact, creep through the Shen–Hedrick–Elkins derivatives in the creepages and in N.
"""

from __future__ import annotations

import logging
import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from vehicle_fmu.contact import ContactGeometry
from vehicle_fmu.contact_data import ContactPoints, RailKinematics
from vehicle_fmu.creep import CreepLaw
from vehicle_fmu.frames import TrajectoryFrames, trajectory_frames
from vehicle_fmu.inertia import FrameLoads, body_loads
from vehicle_fmu.instant_kernel import uniform_instants
from vehicle_fmu.layout import Layout, free_wheelset_layout, vehicle_layout
from vehicle_fmu.newton_kernel import (
    CONSTANT_ARGS,
    INSTANT_ARGS,
    REFRESH_RATE,
    CreepConstants,
    bdf2_step,
    bdf2_step_into,
    newton_base,
)
from vehicle_fmu.outputs import FloorPoints, wheel_outputs
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.state import VehicleState, WheelForces
from vehicle_fmu.suspension import SuspensionForces, suspension_forces
from vehicle_fmu.track import TrackLine
from vehicle_fmu.wheel_instant import published_points

__all__ = ["VehicleModel", "VehicleStepError", "arc_lengths", "step_time",
           "uniform_instant_vehicles"]

log = logging.getLogger(__name__)

CONTACT_MODELS = ("rigid", "hertz")
_INSTANT_ORDER = operator.itemgetter(*INSTANT_ARGS)
_GROUND_ARG, _CAR_ROTATION_ARG = INSTANT_ARGS.index("ground"), INSTANT_ARGS.index("car_rotation")
_DS = 0.05  # arc-length step of the geometric-rate difference [m]

WARM_STEP_TOLERANCE = 1e-5
"""The smallest relative force tolerance of a coupled solve (the monolithic contact solve,
the co-simulation's coupling, both relative to about 1e5 N) that takes warm vehicle steps
(``VehicleModel.step(..., warm=True)``). A warm step's forces differ from those of the step
from scratch within the precision of the latter's Newton test (its increment below 1e-10 m
in the coordinates leaves the accelerations uncertain by about 1e-10 m / (β·h)², a wheelset's
inertia carries that into its normal forces): measured up to 1.4e-2 N in the paper case's
co-simulation (3 s, rigid contact) and 6.4e-2 N (6.4e-7 of the scale) in the fault tests'
Hertz run under six times the record while its wheels were on the rails (later its
wheelsets move metres sideways, where a step's equations have other solutions). A solve to
this tolerance is about 15 times above that scatter. A tighter one takes none: the fault
tests' run at 1e-6 goes another way with warm steps, and a reference solution to 1e-10 relies
on each step being a function of its arguments."""

EQUILIBRIUM_NEWTON_ITERATIONS = 12
"""Iterations :meth:`VehicleModel.equilibrium_state` gives Newton's method on the coordinates
and the normal forces together before the iteration on the coordinates alone decides. From
the level static loads it converges in 5–7 on the paper's curve up to 220 km/h; where no
equilibrium on the rails exists (friction cannot hold the curving force) it wanders for
dozens before it finds a root with the wheelsets metres aside."""


def arc_lengths(s_front0: NDArray | float, speed: NDArray | float, t: float,
                offset: NDArray) -> NDArray:
    """Arc lengths [m] at time ``t`` [s] of points ``offset`` [m] behind a front end that
    starts at ``s_front0`` [m] and runs at ``speed`` [m/s]: ``(s_front0 + speed·t) −
    offset``, in that order (so that a train's points formed at once, per-point
    ``s_front0`` and ``speed``, are each vehicle's own bit for bit)."""
    return s_front0 + speed * t - offset


def uniform_instant_vehicles(vehicles: Sequence[VehicleModel]) -> tuple[NDArray, ...]:
    """The per-vehicle arrays :func:`~vehicle_fmu.instant_kernel.uniform_instants` takes,
    stacked over ``vehicles`` (of one number of bodies and DOFs): the fronts' arc lengths at
    t = 0 [m] and the speeds [m/s] (nv,), the bodies' offsets behind the front (nv, nb) [m],
    the DOFs' body slots (nv, n_dof), the body masses (nv, nb) [kg] and the car body's index
    (nv,) (−1: none)."""
    return (np.array([v.s_front0 for v in vehicles], dtype=float),
            np.array([v.speed for v in vehicles], dtype=float),
            np.stack([v.layout.offset for v in vehicles]).astype(float),
            np.stack([v._kernel_dof for v in vehicles]),
            np.stack([v.layout.mass for v in vehicles]).astype(float),
            np.array([v._floor_points.car for v in vehicles], dtype=np.int64))


def _bdf2_coefficients(h: float, h_prev: float) -> tuple[float, float, float]:
    """a1, a2 and β·h of variable-step BDF2 (q_new = a1·q + a2·q_prev + β·h·q̇_new) for a step
    of size ``h`` after one of ``h_prev`` [s]; backward Euler (1, 0, h) without history."""
    if h_prev > 0:
        w = h / h_prev
        a1, a2, beta = (1 + w) ** 2 / (1 + 2 * w), -(w**2) / (1 + 2 * w), (1 + w) / (1 + 2 * w)
    else:
        a1, a2, beta = 1.0, 0.0, 1.0
    return a1, a2, beta * h


def step_time(state: VehicleState, h: float) -> tuple[float, int, float]:
    """The time grid of a step of size ``h`` [s] from ``state``: ``(t0, k, t_new)`` with
    the end time t_new = t0 + k·h [s], counted from the state's ``t0`` while the step size
    stays ``state.h_prev`` and from ``state.t`` (k = 1) when it changes, so that equal steps
    land on an integer grid."""
    if h == state.h_prev:
        t0, k = state.t0, state.k + 1
    else:
        t0, k = state.t, 1
    return t0, k, t0 + k * h


def _log_contact_loss(t: float, newly: NDArray) -> None:
    """Debug only: a coupled step repeats a step per iteration, and the runner reports each
    loss once (cosim.study.contact_loss)."""
    log.debug("loss of contact at t = %.6g s on wheel(s) %s", t,
              (np.flatnonzero(newly) + 1).tolist())


class VehicleStepError(RuntimeError):
    """The Newton iteration of a step (or of the equilibrium) did not converge."""

    def __init__(self, t: float, quantity: str, value: float, hint: str = "") -> None:
        self.t, self.quantity, self.value, self.hint = t, quantity, value, hint
        super().__init__(f"vehicle step to t = {t:.6g} s did not converge: {quantity} "
                         f"{value:.3e}" + (f" ({hint})" if hint else ""))

    def __reduce__(self) -> tuple:
        # rebuilt from its own arguments (the default passes the message to __init__), so
        # that it crosses process boundaries
        return type(self), (self.t, self.quantity, self.value, self.hint)


@dataclass(frozen=True)
class _Geometry:
    """What the frames of one instant fix: F = force0 + ground·a_g − K0·q − C0·q̇ + gyroscopic
    + creep (+ Hertz) on the DOF, with K0, C0 the suspension and the frame-fixed inertial
    derivatives."""

    t: float
    frames: TrajectoryFrames
    loads: FrameLoads
    force0: NDArray  # (n_dof,)
    ground: NDArray  # (n_dof, 3)
    stiffness0: NDArray  # K0 (n_dof, n_dof)
    damping0: NDArray  # C0 (n_dof, n_dof), without the gyroscopic terms
    yaw_rate: NDArray  # κ·cos φ at each wheel's wheelset [1/m]
    creep_q: NDArray  # ∂ξ/∂q with the frame's yaw rate, (n_wheels, 3, n_dof)


@dataclass(frozen=True)
class _Evaluation:
    force: NDArray  # F (n_dof,), without the rigid normal forces' Gᵀ·N (with their turn)
    d_dq: NDArray  # −∂F/∂q
    d_dqd: NDArray  # −∂F/∂q̇
    normal: NDArray  # N used (rigid: the current multipliers; hertz: from the gaps)
    d_dnormal: NDArray  # ∂F/∂N through the creep forces and the turn (n_dof, n_wheels)
    creepage: NDArray
    creep: NDArray


class VehicleModel:
    """A railway vehicle running at constant speed along a track line.

    Parameters
    ----------
    params
        The vehicle type.
    track_line
        The track it runs on (geometry by arc length).
    speed_mps
        Constant running speed v > 0 [m/s].
    s_front0
        Arc length of the vehicle's front end (car-body front, ``vehicle_length/2`` ahead of
        the car-body centre) at t = 0 [m].
    contact
        ``"rigid"`` (normal forces as constraint forces) or ``"hertz"`` (elastic, loss of
        contact allowed).
    conicity
        Wheel conicity λ (rolling radius r0 ± λ·y; contact angle atan λ).
    friction
        Coulomb coefficient μ; default the parameter set's (0.3 for "pioneer").
    creep_scale
        Factor on Kalker's coefficients (1 for the physical law).
    gravity
        g [m/s²].
    track_index
        1-based index j of the track, reported in :meth:`wheel_points`.
    layout
        Topology; default the 38-DOF vehicle of ``params``.

    Notes
    -----
    The model is immutable after construction; states are values (:class:`VehicleState`).
    """

    def __init__(
        self,
        params: VehicleParameters,
        track_line: TrackLine,
        speed_mps: float,
        s_front0: float,
        contact: str = "rigid",
        conicity: float = 0.05,
        friction: float | None = None,
        creep_scale: float = 1.0,
        gravity: float = 9.81,
        track_index: int = 1,
        layout: Layout | None = None,
    ) -> None:
        problems = []
        if not np.isfinite(speed_mps) or speed_mps <= 0:
            problems.append(f"speed_mps must be positive, got {speed_mps!r}")
        if contact not in CONTACT_MODELS:
            problems.append(f"contact must be one of {CONTACT_MODELS}, got {contact!r}")
        if not 0.0 < conicity < 0.5:
            problems.append(f"conicity must lie in (0, 0.5), got {conicity!r}")
        mu = params.friction if friction is None else float(friction)
        if mu <= 0:
            problems.append(f"friction must be positive, got {friction!r}")
        if creep_scale <= 0:
            problems.append(f"creep_scale must be positive, got {creep_scale!r}")
        if not np.isfinite(s_front0):
            problems.append("s_front0 must be finite")
        if problems:
            raise ValueError("VehicleModel: " + "; ".join(problems))
        self.params = params
        self.track = track_line
        self.speed = float(speed_mps)
        self.s_front0 = float(s_front0)
        self.contact = contact
        self.conicity = float(conicity)
        self.friction = mu
        self.creep_scale = float(creep_scale)
        self.gravity = float(gravity)
        self.track_index = int(track_index)
        self.layout = layout if layout is not None else vehicle_layout(params, gravity)
        lay = self.layout
        self.spin_rate = self.speed / params.wheel_radius
        diag = np.concatenate([lay.mass[:, None].repeat(3, axis=1), lay.inertia], axis=1)
        self.mass = diag.reshape(-1)[lay.dof]
        self.geometry = ContactGeometry.build(
            lay, self.conicity, params.contact_semi_spacing, params.wheel_radius, self.speed
        )
        self.creep_law = CreepLaw(
            params.wheel_radius, params.rail_crown_radius, params.young_modulus,
            params.poisson_ratio, mu, self.creep_scale,
        )
        g = self.geometry.gap
        inv_m = 1.0 / self.mass
        self._normal_solve = np.linalg.solve((g * inv_m) @ g.T, g)  # (n, n_dof)
        if contact == "rigid":
            self._reduction = self.geometry.reduction
            self._rail_map = self.geometry.dependent_from_rail
        else:
            self._reduction = np.eye(lay.n_dof)
            self._rail_map = np.zeros((lay.n_dof, self.geometry.n_wheels))
        self._ind = np.array([int(np.flatnonzero(self._reduction[:, c] == 1.0)[0])
                              for c in range(self._reduction.shape[1])])
        self._cache: dict[float, _Geometry] = {}
        self._wheel_bodies = self.layout.wheelsets[self.geometry.wheelset_of_wheel]
        self._instant_cache: dict[tuple[float, float, float], tuple] = {}
        self._suspension_cache: dict[tuple[float, float], SuspensionForces] = {}
        self._uniform_cache: dict[tuple[float, float, float], list] = {}
        self._kernel_dof = np.ascontiguousarray(self.layout.dof, dtype=np.int64)
        self._wheelset_y = np.array([self.layout.slot_of(int(b), "y")
                                     for b in self.layout.wheelsets])
        slot_body, slot = np.divmod(lay.dof, 6)
        same = slot_body[:, None] == slot_body[None, :]
        r38, c38 = np.nonzero(same)
        # rotation DOF, their index among the body rates (nb, 3), and the gyroscopic
        # Jacobian's entries: (body, slot pair) of each (row, column) of the DOF matrices
        rot_dof = np.flatnonzero(slot >= 3)
        rot = (slot[r38] >= 3) & (slot[c38] >= 3)
        self._rotation_blocks = (
            rot_dof, 3 * slot_body[rot_dof] + slot[rot_dof] - 3, slot_body[r38][rot],
            (slot[r38][rot] - 3, slot[c38][rot] - 3), r38[rot], c38[rot],
        )
        self._static_loads = self._level_static_loads()
        # constant blocks of the Newton matrix: TᵀMT, S_N·T and S_N·M⁻¹
        red = self._reduction
        self._newton_constants = (red.T @ (self.mass[:, None] * red), self._normal_solve @ red,
                                  self._normal_solve / self.mass[None, :])
        self.compiled = True
        self._weight = float(self.layout.mass.sum() * self.gravity)
        p = params
        self._floor_points = FloorPoints.build(self.layout, self.speed, self.gravity,
                                               p.bogie_semi_spacing,
                                               p.floor_height - p.car_cg_height)
        self._kernel_data = self._kernel_constants()
        self._kernel_args = operator.itemgetter(*CONSTANT_ARGS)(self._kernel_data)
        size = self.factor_size
        self._factors = np.empty((size, size))
        self._pivots = np.empty(size, dtype=np.int64)
        self._last_step: tuple | None = None
        """(start state, h, q̈, N) of the last compiled step, whose Newton factors
        ``_factors`` and ``_pivots`` hold (a warm step's start)."""

    @property
    def factor_size(self) -> int:
        """Order of the compiled step's Newton matrix: independent accelerations and wheels."""
        return len(self._ind) + self.n_wheels

    def _kernel_constants(self) -> dict:
        """The constants of :func:`vehicle_fmu.newton_kernel.bdf2_step` by name (those of
        :data:`~vehicle_fmu.newton_kernel.CONSTANT_ARGS`), C-contiguous float64 or int64
        arrays, floats and booleans."""
        cg, lay = self.geometry, self.layout
        rot_dof, rot_rate, entry_body, entry_slots, rows, cols = self._rotation_blocks
        support = []
        for k in range(cg.n_wheels):
            used = (np.any(cg.creep_q[k] != 0, axis=0) | np.any(cg.creep_q_kappa[k] != 0, axis=0)
                    | np.any(cg.creep_v[k] != 0, axis=0) | np.any(cg.creep_map[:, k] != 0, axis=1)
                    | (cg.gap[k] != 0))
            support.append(np.flatnonzero(used))
        width = max((len(d) for d in support), default=0)
        wheel_dofs = np.zeros((cg.n_wheels, width), dtype=np.int64)
        for k, dofs in enumerate(support):
            # pad with coordinates outside the wheel's support: their coefficients are zero
            spare = np.setdiff1d(np.arange(lay.n_dof), dofs)[: width - len(dofs)]
            wheel_dofs[k] = np.concatenate([dofs, spare])

        def position_in(dof: NDArray) -> NDArray:
            """Where each wheel's coordinate ``dof[k]`` is among its ``wheel_dofs[k]``."""
            return np.array([int(np.flatnonzero(wheel_dofs[k] == dof[k])[0])
                             for k in range(cg.n_wheels)], dtype=np.int64)

        red = self._reduction
        t_rows, t_cols = np.nonzero(red)  # row-major: sorted by row
        t_row_start = np.searchsorted(t_rows, np.arange(lay.n_dof + 1)).astype(np.int64)
        creep = CreepConstants(self.creep_law)
        _, normal_of_x, normal_scaled = self._newton_constants
        contiguous = np.ascontiguousarray
        floor = self._floor_points
        return dict(
            ind=contiguous(self._ind, dtype=np.int64), side=contiguous(cg.side, dtype=float),
            conicity=float(cg.conicity), semi_spacing=float(cg.semi_spacing),
            wheel_radius=float(cg.wheel_radius), speed=float(cg.speed), weight=self._weight,
            static_loads=contiguous(self._static_loads, dtype=float),
            floor_dofs=(contiguous(floor.dofs, dtype=np.int64) if floor.car >= 0
                        else np.zeros(6, dtype=np.int64)),
            gravity=float(floor.gravity), car_height=float(floor.height),
            floor_arms=contiguous(floor.arms if floor.car >= 0 else np.zeros((0, 3))),
            rot_dof=rot_dof.astype(np.int64), rot_body=(rot_rate // 3).astype(np.int64),
            rot_axis=(rot_rate % 3).astype(np.int64), pair_rows=rows.astype(np.int64),
            pair_cols=cols.astype(np.int64), pair_body=entry_body.astype(np.int64),
            pair_i=entry_slots[0].astype(np.int64), pair_j=entry_slots[1].astype(np.int64),
            gap=contiguous(cg.gap), creep_v=contiguous(cg.creep_v), wheel_dofs=wheel_dofs,
            creep_map_loc=contiguous(np.stack([cg.creep_map[wheel_dofs[k], k]
                                               for k in range(cg.n_wheels)])),
            root=float(np.sqrt(1.0 + self.conicity**2)), hertz=self.contact == "hertz",
            hertz_stiffness=float(self.params.hertz_stiffness), size=creep.size,
            m_a=creep.semi_axes[0], m_b=creep.semi_axes[1], coef=creep.coefficients,
            friction=creep.friction, t_rows=t_rows.astype(np.int64),
            t_cols=t_cols.astype(np.int64), t_vals=contiguous(red[t_rows, t_cols]),
            t_row_start=t_row_start,
            rail_map=contiguous(self._rail_map), mass=contiguous(self.mass),
            normal_solve=contiguous(self._normal_solve),
            normal_of_x=contiguous(normal_of_x),
            normal_scaled=contiguous(normal_scaled), rigid=self.contact == "rigid",
            wheel_y=contiguous(cg.wheel_y, dtype=np.int64),
            wheel_roll=contiguous(cg.wheel_roll, dtype=np.int64),
            wheel_y_loc=position_in(cg.wheel_y), wheel_roll_loc=position_in(cg.wheel_roll),
            tilt=float(cg.tilt), roll_lever=float(cg.roll_lever),
        )

    # -- alternative constructors and properties -----------------------------------------
    @classmethod
    def free_wheelset(
        cls, params: VehicleParameters, track_line: TrackLine, speed_mps: float, s0: float,
        **options,
    ) -> VehicleModel:
        """A single wheelset without suspension (5 DOF, 2 wheels) at arc length ``s0``."""
        return cls(params, track_line, speed_mps, s0, layout=free_wheelset_layout(params),
                   **options)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom (38 for the vehicle)."""
        return self.layout.n_dof

    @property
    def n_wheels(self) -> int:
        return self.geometry.n_wheels

    @property
    def dof_names(self) -> tuple[str, ...]:
        """``body.slot`` name of each coordinate."""
        return self.layout.dof_names

    @property
    def static_wheel_loads(self) -> NDArray:
        """Vertical wheel loads P_static at rest on level straight rigid track [N], (n,)."""
        return self._static_loads.copy()

    def body_arc_lengths(self, t: float) -> NDArray:
        """Arc length s_i(t) of each body's trajectory frame [m], shape (nb,)."""
        return arc_lengths(self.s_front0, self.speed, t, self.layout.offset)

    def wheel_points(self, t: float) -> ContactPoints:
        """The wheels' contact points at time t (k = 1..n: wheelset (k+1)//2, odd left):
        arc length ``s_front0 + speed·t − d_k`` (d_k: :attr:`wheel_offsets`).

        The fields other than ``s`` are read-only arrays shared by all calls.
        """
        offset, track, speed, y, active = self._wheel_point_constants
        s = arc_lengths(self.s_front0, self.speed, float(t), offset)  # float64 (n,)
        return ContactPoints.trusted(track, s, speed, y, active)

    def published_wheel_points(self, t: float, s_origin: float, span: tuple[float, float]
                               ) -> tuple[NDArray, NDArray, int]:
        """The wheels' contact points at time ``t`` [s] as a vehicle FMU publishes them, in
        one compiled call (:func:`vehicle_fmu.wheel_instant.published_points`): ``outputs``
        (n, 3), per wheel its arc length from ``s_origin`` [m] (that of :meth:`wheel_points`
        minus ``s_origin``, bit for bit), speed [m/s] and lateral position [m]; ``within``
        (n,) bool, whether :meth:`wheel_points`' arc length lies in ``span`` = (low, high)
        [m], both included; and how many do. The tracks are :attr:`wheel_tracks`."""
        offset, _, speed, y, _ = self._wheel_point_constants
        return published_points(self.s_front0, self.speed, float(t), offset, speed, y,
                                float(s_origin), float(span[0]), float(span[1]))

    @property
    def wheel_tracks(self) -> NDArray:
        """The track index of each wheel's contact point, int64 (n_wheels,), read-only (the
        ``track`` of :meth:`wheel_points`)."""
        return self._wheel_point_constants[1]

    @property
    def wheel_offsets(self) -> NDArray:
        """Distance d_k [m] of each wheel's contact point behind the front end along the
        track, shape (n_wheels,), read-only (:meth:`wheel_points`)."""
        return self._wheel_point_constants[0]

    @cached_property
    def _wheel_point_constants(self) -> tuple[NDArray, ...]:
        """Each wheel's offset d_k and the fixed fields of :meth:`wheel_points`, read-only."""
        n = self.n_wheels
        fixed = (np.repeat(self.layout.offset[self.layout.wheelsets], 2),
                 np.full(n, self.track_index, dtype=np.int64), np.full(n, self.speed),
                 self.geometry.side * self.params.contact_semi_spacing,
                 np.ones(n, dtype=bool))
        for array in fixed:
            array.flags.writeable = False
        return fixed

    # -- geometry and loads --------------------------------------------------------------
    def _geometry_at(self, t: float) -> _Geometry:
        geo = self._cache.get(t)
        if geo is not None:
            return geo
        s = self.body_arc_lengths(t)
        frames = trajectory_frames(self.track, s)
        susp = self._suspension(s, frames)
        cg = self.geometry
        ws = self._wheel_bodies
        yaw = frames.curvature[ws] * np.cos(frames.cant[ws])
        xq = cg.creep_q + yaw[:, None, None] * cg.creep_q_kappa
        loads = FrameLoads.build(self.layout, frames, self.speed, self.spin_rate, self.gravity)
        force0, ground, stiffness0, damping0 = loads.on_dof(
            self.layout.dof, susp.stiffness, susp.damping, susp.force)
        geo = _Geometry(t, frames, loads, force0, ground, stiffness0, damping0, yaw, xq)
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[t] = geo
        return geo

    def _suspension(self, s: NDArray, frames: TrajectoryFrames) -> SuspensionForces:
        """Suspension K, C, f on the DOF for the bodies at arc lengths ``s`` with their
        ``frames``; reused while the track is uniform from _DS behind the last body to _DS
        ahead of the first (a tangent or a circular arc), where they do not depend on the
        position."""
        uniform = self.track.uniform_around(s, _DS)
        key = (float(frames.curvature[0]), float(frames.cant[0])) if uniform else None
        if key is not None and key in self._suspension_cache:
            return self._suspension_cache[key]
        # the frames at s ± _DS give the geometric deformation rates
        ahead, behind = (trajectory_frames(self.track, s + ds) for ds in (_DS, -_DS))
        susp = self._select(suspension_forces(self.layout, frames, ahead, behind, self.speed,
                                              _DS))
        if key is not None:
            if len(self._suspension_cache) > 16:
                self._suspension_cache.clear()
            self._suspension_cache[key] = susp
        return susp

    def _select(self, susp: SuspensionForces) -> SuspensionForces:
        d = self.layout.dof
        return SuspensionForces(susp.stiffness[d][:, d], susp.damping[d][:, d], susp.force[d])

    def _evaluate(
        self, q: NDArray, qd: NDArray, geo: _Geometry, rail: RailKinematics,
        ground_acc: NDArray, normal: NDArray, elastic: bool | None = None,
    ) -> _Evaluation:
        lay, cg = self.layout, self.geometry
        rot_dof, rot_rate, entry_body, entry_slots, rows, cols = self._rotation_blocks
        rate = np.zeros((lay.n_bodies, 3))
        rate.reshape(-1)[rot_rate] = qd[rot_dof]
        moment, d_rot = geo.loads.gyroscopic(rate)
        force = (geo.force0 + geo.ground @ ground_acc - geo.stiffness0 @ q
                 - geo.damping0 @ qd)
        force[rot_dof] += moment.reshape(-1)[rot_rate]
        kq = geo.stiffness0.copy()
        kqd = geo.damping0.copy()
        kqd[rows, cols] -= d_rot[entry_body, entry_slots[0], entry_slots[1]]
        if elastic if elastic is not None else self.contact == "hertz":
            gap = cg.gap @ q - cg.rail_offset(rail.u)
            pen = np.clip(-gap, 0.0, None)
            c_h = self.params.hertz_stiffness
            normal = c_h * pen**1.5
            force += cg.gap.T @ normal
            kq += cg.gap.T @ ((1.5 * c_h * np.sqrt(pen))[:, None] * cg.gap)
        xq = geo.creep_q
        xi = (np.einsum("kij,j->ki", xq, q) + np.einsum("kij,j->ki", cg.creep_v, qd)
              + cg.creepage_constant(geo.yaw_rate, rail.u[:, 0], rail.v[:, 0], rail.vx,
                                     rail.yaw))
        root = np.sqrt(1.0 + self.conicity**2)
        magnitude = np.clip(normal, 0.0, None) * root
        creep, dcreep, dcreep_dn = self.creep_law.forces(xi, magnitude)
        dcreep_dn = dcreep_dn * root
        cmap = cg.creep_map
        force += cmap.reshape(lay.n_dof, -1) @ creep.reshape(-1)
        d_dn = np.einsum("dki,ki->dk", cmap, dcreep_dn)
        flat = cmap.reshape(lay.n_dof, -1)
        kq -= flat @ np.einsum("kij,kjn->kin", dcreep, xq).reshape(-1, lay.n_dof)
        kqd -= flat @ np.einsum("kij,kjn->kin", dcreep, cg.creep_v).reshape(-1, lay.n_dof)
        # the normal forces turned by the gap's second-order part (ContactGeometry)
        turn = cg.normal_turn(q, rail.u[:, 0])
        wheels, wy, wr = np.arange(cg.n_wheels), cg.wheel_y, cg.wheel_roll
        np.add.at(force, wy, turn[:, 0] * normal)
        np.add.at(force, wr, turn[:, 1] * normal)
        np.add.at(d_dn, (wy, wheels), turn[:, 0])
        np.add.at(d_dn, (wr, wheels), turn[:, 1])
        np.add.at(kq, (wy, wr), cg.tilt * normal)
        np.add.at(kq, (wr, wy), cg.tilt * normal)
        np.add.at(kq, (wr, wr), cg.roll_lever * normal)
        if elastic if elastic is not None else self.contact == "hertz":
            kq += d_dn @ ((1.5 * self.params.hertz_stiffness * np.sqrt(pen))[:, None] * cg.gap)
        return _Evaluation(force, kq, kqd, normal, d_dn, xi, creep)

    def _coordinates(self, ind: NDArray, rail_part: NDArray) -> NDArray:
        return self._reduction @ ind + self._rail_map @ rail_part

    def _multipliers(self, qdd: NDArray, force: NDArray) -> NDArray:
        return self._normal_solve @ (qdd - force / self.mass)

    # -- static and quasi-static states --------------------------------------------------
    def _level_static_loads(self) -> NDArray:
        n = self.n_wheels
        nb = self.layout.n_bodies
        level = TrajectoryFrames(
            s=np.zeros(nb), rotation=np.repeat(np.eye(3)[None], nb, axis=0),
            origin=np.zeros((nb, 3)), omega=np.zeros((nb, 3)), omega_rate=np.zeros((nb, 3)),
            curvature=np.zeros(nb), cant=np.zeros(nb),
        )
        load, _, _ = body_loads(self.layout, level, np.zeros((nb, 6)), np.zeros((nb, 6)),
                                0.0, 0.0, self.gravity, np.zeros(3))
        susp = self._select(suspension_forces(self.layout, level, level, level, 0.0, 1.0))
        force = load.reshape(-1)[self.layout.dof] + susp.force
        normal = self._multipliers(np.zeros(self.n_dof), force)
        return self.geometry.wheel_forces(normal, np.zeros((n, 3)), np.zeros(self.n_dof))[:, 2]

    def initial_state(self, q: ArrayLike | None = None, qd: ArrayLike | None = None,
                      normal_force: ArrayLike | None = None) -> VehicleState:
        """A state at t = 0 with given coordinates and velocities (no step history)."""
        n = self.n_dof
        q = np.zeros(n) if q is None else np.array(q, dtype=float)
        qd = np.zeros(n) if qd is None else np.array(qd, dtype=float)
        normal = (self._static_loads.copy() if normal_force is None
                  else np.array(normal_force, dtype=float))
        return VehicleState(
            t=0.0, q=q, qd=qd, qdd=np.zeros(n), normal_force=normal, q_prev=q.copy(),
            qd_prev=qd.copy(), h_prev=0.0, t0=0.0, k=0,
            contact_lost_at=np.full(self.n_wheels, np.nan),
        )

    def equilibrium_state(self, t: float = 0.0, tol: float = 1e-9,
                          max_iter: int = 50) -> VehicleState:
        """Quasi-static equilibrium on rigid track at the position of time ``t``.

        Solves Tᵀ·F(q, N) = 0 for the independent coordinates, N = −S_N·M⁻¹·F(q, N) the
        rigid contact's multipliers at q̈ = 0 (gravity, centrifugal and curving creep
        forces, cant; q̇ = q̈ = 0), with least-squares steps (the vehicle's longitudinal
        position is indeterminate on straight track; the minimum-norm solution keeps it).
        It stops when the coordinates' step is below ``tol`` [m, rad] and the normal
        forces change by less than 1e-7 of the weight in an iteration. Newton's method on the
        coordinates and the normal forces together comes first
        (:meth:`_equilibrium_newton`, 5–7 iterations on the paper's curve up to 220 km/h);
        when it has not converged within :data:`EQUILIBRIUM_NEWTON_ITERATIONS`, the
        iteration on the coordinates with the multipliers of each evaluation decides
        (:meth:`_equilibrium_fixed_point`, which diverges where friction cannot hold the
        vehicle in the curve, while the joint iteration may wander off to a root metres
        off the rails). For Hertz contact the static wheel approach is included.

        Raises
        ------
        VehicleStepError
            If the iteration does not converge.
        """
        geo = self._geometry_at(t)
        rail = RailKinematics.zeros(self.n_wheels)
        found = self._equilibrium_newton(geo, rail, tol, min(max_iter,
                                                             EQUILIBRIUM_NEWTON_ITERATIONS))
        ind, normal = found if found is not None else self._equilibrium_fixed_point(
            geo, rail, tol, max_iter)
        q = self.geometry.reduction @ ind
        if self.contact == "hertz":
            q = self._hertz_equilibrium(q, normal, geo, rail, tol, max_iter)
        state = self.initial_state(q, np.zeros(self.n_dof), normal)
        return VehicleState(**{**state.__dict__, "t": float(t), "t0": float(t)})

    def _equilibrium_newton(self, geo: _Geometry, rail: RailKinematics, tol: float,
                            max_iter: int) -> tuple[NDArray, NDArray] | None:
        """Newton's method on the independent coordinates and the normal forces of the
        equilibrium together, from the level static loads: the residual (TᵀF, S(F) − N),
        S(F) = −S_N·M⁻¹·F, with F's derivatives −K (``d_dq``) and ∂F/∂N (``d_dnormal``,
        the creep forces' and the turn's). Returns the coordinates and the normal forces of
        the last step, or None if the tests of :meth:`equilibrium_state` are not met within
        ``max_iter`` iterations."""
        zero_qd = np.zeros(self.n_dof)
        normal = self._static_loads.copy()
        red = self.geometry.reduction
        n_x, n_w = red.shape[1], self.n_wheels
        ind = np.zeros(n_x)
        per_mass = self._newton_constants[2]  # S_N·M⁻¹
        jacobian = np.empty((n_x + n_w, n_x + n_w))
        for _ in range(max_iter):
            ev = self._evaluate(red @ ind, zero_qd, geo, rail, np.zeros(3), normal,
                                elastic=False)
            new_normal = self._multipliers(np.zeros(self.n_dof), ev.force)
            residual = np.concatenate([red.T @ ev.force, new_normal - normal])
            k_red = ev.d_dq @ red
            jacobian[:n_x, :n_x] = red.T @ k_red
            jacobian[:n_x, n_x:] = -(red.T @ ev.d_dnormal)
            jacobian[n_x:, :n_x] = -(per_mass @ k_red)
            jacobian[n_x:, n_x:] = np.eye(n_w) + per_mass @ ev.d_dnormal
            if not (np.isfinite(jacobian).all() and np.isfinite(residual).all()):
                return None
            step = scipy.linalg.lstsq(jacobian, residual, cond=1e-12)[0]
            ind = ind + step[:n_x]
            normal = normal + step[n_x:]
            if (np.max(np.abs(step[:n_x])) < tol
                    and np.max(np.abs(step[n_x:])) < 1e-7 * self._weight):
                return ind, normal
        return None

    def _equilibrium_fixed_point(self, geo: _Geometry, rail: RailKinematics, tol: float,
                                 max_iter: int) -> tuple[NDArray, NDArray]:
        """The equilibrium by Newton's method on the coordinates alone, the normal forces
        the multipliers of each evaluation (linear convergence: 18 iterations on the
        paper's curve at 120 km/h): the coordinates and the last multipliers. Raises
        :class:`VehicleStepError` (with :meth:`_curving_hint`) if it does not converge."""
        t = geo.t
        zero_qd = np.zeros(self.n_dof)
        normal = self._static_loads.copy()
        red = self.geometry.reduction
        ind = np.zeros(red.shape[1])

        def failed(increment: float) -> VehicleStepError:
            return VehicleStepError(t, "equilibrium increment", increment, self._curving_hint(t))

        for _ in range(max_iter):
            ev = self._evaluate(red @ ind, zero_qd, geo, rail, np.zeros(3), normal,
                                elastic=False)
            residual = red.T @ ev.force
            jacobian = red.T @ ev.d_dq @ red
            if not (np.isfinite(jacobian).all() and np.isfinite(residual).all()):
                raise failed(math.inf)  # the iteration diverged before max_iter
            new_normal = self._multipliers(np.zeros(self.n_dof), ev.force)
            step = scipy.linalg.lstsq(jacobian, residual, cond=1e-12)[0]
            ind = ind + step
            change = np.max(np.abs(new_normal - normal))
            normal = new_normal
            if np.max(np.abs(step)) < tol and change < 1e-7 * self._weight:
                return ind, normal
        raise failed(float(np.max(np.abs(step))))

    def _curving_hint(self, t: float) -> str:
        """Why a curving equilibrium may not exist: the uncompensated lateral acceleration
        a = v²κ·cos θ − g·sin θ (cant θ) against what friction holds, μ·g, in this model
        without a flange (creep forces alone carry the lateral load)."""
        s = self.body_arc_lengths(t)[0]
        kappa, cant = float(self.track.curvature(s)), float(self.track.cant(s))
        lateral = abs(self.speed**2 * kappa * np.cos(cant) - self.gravity * np.sin(cant))
        held = self.friction * self.gravity
        if lateral < 0.5 * held:
            return ""
        return (f"the uncompensated lateral acceleration at {self.speed * 3.6:.4g} km/h is "
                f"{lateral:.3g} m/s², against μ·g = {held:.3g} m/s² that the creep forces "
                "can hold without a flange: lower the speed or raise the friction")

    def _hertz_equilibrium(self, q: NDArray, normal: NDArray, geo: _Geometry,
                           rail: RailKinematics, tol: float, max_iter: int) -> NDArray:
        cg = self.geometry
        approach = (np.clip(normal, 0.0, None) / self.params.hertz_stiffness) ** (2.0 / 3.0)
        q = q + np.linalg.lstsq(cg.gap, -approach, rcond=None)[0]
        zero = np.zeros(self.n_dof)
        for _ in range(max_iter):
            ev = self._evaluate(q, zero, geo, rail, np.zeros(3), normal)
            step = scipy.linalg.lstsq(ev.d_dq, ev.force, cond=1e-12)[0]
            q = q + step
            normal = ev.normal
            if np.max(np.abs(step)) < tol:
                return q
        raise VehicleStepError(geo.t, "Hertz equilibrium increment", float(np.max(np.abs(step))))

    # -- time stepping -------------------------------------------------------------------
    def step(
        self,
        state: VehicleState,
        h: float,
        rail: RailKinematics | None = None,
        ground_acc: ArrayLike | None = None,
        tol: float = 1e-10,
        max_iter: int = 30,
        warm: bool = False,
    ) -> tuple[VehicleState, WheelForces]:
        """Advance one implicit step from ``state.t`` to ``state.t + h``.

        Parameters
        ----------
        state
            The state at the start of the step.
        h
            Step size [s] > 0.
        rail
            Rail-head motion under each wheel at the END of the step (T components, total
            time derivatives following the wheel); ``None`` for rigid motionless rails.
        ground_acc
            Ground acceleration in G at the END of the step [m/s²], shape (3,).
        tol
            Convergence tolerance on the coordinate increment [m, rad].
        max_iter
            Newton iterations allowed.
        warm
            A repeated step: when this model's last step (compiled) was from the same
            ``state`` object with the same ``h``, Newton's method starts from its solution
            with its factored matrix (a coupling iteration's new rail motion is close to the
            last one's), and the result agrees with a step from scratch to ``tol`` instead
            of bit for bit. Otherwise, and by default, the step depends on its arguments
            only. A warm step that does not converge is taken again from scratch.

        Returns
        -------
        state, forces
            The end-of-step state and wheel forces.

        Raises
        ------
        VehicleStepError
            If Newton's method does not converge.
        """
        if not h > 0:
            raise ValueError(f"step size must be positive, got {h!r}")
        t0, k, t_new = step_time(state, h)
        if rail is None:
            rail = RailKinematics.zeros(self.n_wheels)
        if self.compiled:
            return self._step_compiled(state, h, t0, k, t_new, rail, ground_acc, tol, max_iter,
                                       warm)
        acc = np.zeros(3) if ground_acc is None else np.asarray(ground_acc, dtype=float)
        geo = self._geometry_at(t_new)
        a1, a2, bh = _bdf2_coefficients(h, state.h_prev)
        q, qd, qdd, normal, creep, creepage = self._step_numpy(
            state, geo, rail, acc, a1, a2, bh, tol, max_iter, t_new)
        lost = state.contact_lost_at.copy()
        newly = (normal <= 0.0) & np.isnan(lost)
        if newly.any():
            _log_contact_loss(t_new, newly)
        lost[newly] = t_new
        new_state = VehicleState(
            t=t_new, q=q, qd=qd, qdd=qdd, normal_force=normal, q_prev=state.q.copy(),
            qd_prev=state.qd.copy(), h_prev=float(h), t0=t0, k=k, contact_lost_at=lost,
        )
        return new_state, self._outputs(new_state, geo, creep, creepage, acc)

    def _compiled_path_intact(self) -> bool:
        """Whether :meth:`step_into`'s compiled call is what :meth:`step` would do: the
        methods and module functions of :data:`COMPILED_STEP_PATH` neither replaced on this
        instance, nor overridden by its class, nor replaced in this module (a test that
        injects a failure into ``step``, say, then sees it through :meth:`step_into`)."""
        cls, own = type(self), self.__dict__
        for name, function in _COMPILED_PATH_METHODS:
            if name in own or getattr(cls, name) is not function:
                return False
        return bdf2_step is _COMPILED_PATH_KERNEL and step_time is _COMPILED_PATH_TIME

    def _check_step_into(self, rails: NDArray, on_rails: NDArray, acc: NDArray,
                         force_out: NDArray, floor_out: NDArray, offset_out: NDArray) -> None:
        """Refuse arrays of :meth:`step_into` of other shapes (the compiled call does not
        check its indices) and outputs that are not writeable float64 arrays."""
        shapes = self._step_into_shapes
        given = (rails.shape, on_rails.shape, acc.shape, force_out.shape, floor_out.shape,
                 offset_out.shape)
        float64 = np.float64
        if (given == shapes and force_out.dtype == float64 and floor_out.dtype == float64
                and offset_out.dtype == float64 and force_out.flags.writeable
                and floor_out.flags.writeable and offset_out.flags.writeable):
            return
        names = ("rails", "on_rails", "ground_acc", "force_out", "floor_out", "offset_out")
        for name, got, shape in zip(names, given, shapes, strict=True):
            if got != shape:
                raise ValueError(f"step_into: {name} must have shape {shape}, got {got}")
        raise ValueError("step_into: force_out, floor_out and offset_out must be writeable "
                         "float64 arrays")

    @cached_property
    def _step_into_shapes(self) -> tuple[tuple[int, ...], ...]:
        """The shapes :meth:`_check_step_into` asks for, in its order."""
        nw = self.n_wheels
        return ((nw, 8), (nw,), (3,), (nw, 3), (self._kernel_data["floor_arms"].shape[0], 2),
                (len(self._wheelset_y),))

    def _kernel_call(self, state: VehicleState, h: float, t_new: float, warm: bool,
                     call: Callable[[bool, NDArray, NDArray], tuple]) -> tuple:
        """The outputs of a compiled step's kernel, ``call(reuse, q̈, N)`` (the kernel's
        ``reuse`` and the q̈ and N its Newton iteration starts from; its outputs begin with
        q, q̇, q̈, N and end with the iterations and the last increment).

        With ``warm``, when this model's last compiled step was from ``state`` with ``h``,
        the kernel starts from that step's solution with its kept factors, and again from
        scratch (the start state's q̈ and N) when they do not serve (no convergence, or a
        singular matrix on the way); otherwise from scratch. The step is kept for the next
        warm one.

        Raises
        ------
        VehicleStepError
            The step from scratch did not converge (at ``t_new`` [s]).
        """
        last, self._last_step = self._last_step, None  # the factors change from here
        out = None
        if warm and last is not None and last[0] is state and last[1] == h:
            try:
                out = call(True, last[2], last[3])
            except np.linalg.LinAlgError:  # a singular matrix formed on the way
                out = None
            if out is not None and not out[-2]:  # the kept factors did not serve
                out = None
        if out is None:
            out = call(False, state.qdd, state.normal_force)
        if not out[-2]:
            raise VehicleStepError(t_new, "increment", float(out[-1]))
        self._last_step = (state, h, out[2], out[3])
        return out

    def _step_compiled(self, state: VehicleState, h: float, t0: float, k: int, t_new: float,
                       rail: RailKinematics, ground_acc: ArrayLike | None, tol: float,
                       max_iter: int, warm: bool = False) -> tuple[VehicleState, WheelForces]:
        """:meth:`step` by one call of :func:`newton_kernel.bdf2_step`, which also forms the
        end-of-step state's arrays and the outputs (the same values as :meth:`_outputs`)."""
        a1, a2, bh, instant = self._instant_args(t_new, h, state.h_prev)
        contiguous = np.ascontiguousarray
        acc = np.zeros(3) if ground_acc is None else contiguous(ground_acc, dtype=float)
        rail_arrays = tuple(contiguous(x, dtype=float)
                            for x in (rail.u, rail.v, rail.a, rail.vx, rail.yaw))

        def call(reuse: bool, start_qdd: NDArray, start_normal: NDArray) -> tuple:
            return bdf2_step(
                state.q, state.qd, state.q_prev, state.qd_prev, start_qdd, start_normal,
                state.contact_lost_at, *rail_arrays, acc, a1, a2, bh, float(t_new),
                float(tol), int(max_iter), self._factors, self._pivots, reuse, *instant,
                *self._kernel_args)

        (q, qd, qdd, normal, q_prev, qd_prev, lost, lost_out, newly, in_contact, force, indices,
         creepage, floor, _, _) = self._kernel_call(state, h, t_new, warm, call)
        if newly:
            _log_contact_loss(t_new, (normal <= 0.0) & np.isnan(state.contact_lost_at))
        new_state = VehicleState.of_arrays(t_new, q, qd, qdd, normal, q_prev, qd_prev, float(h),
                                           t0, k, lost)
        return new_state, WheelForces.of_arrays(
            t_new, force, indices[0], indices[1], indices[2], indices[3], in_contact, lost_out,
            creepage, floor)

    def step_into(self, state: VehicleState, h: float, rails: NDArray, on_rails: NDArray,
                  ground_acc: NDArray, force_out: NDArray, floor_out: NDArray,
                  offset_out: NDArray, tol: float = 1e-10, max_iter: int = 30,
                  warm: bool = False) -> VehicleState:
        """:meth:`step` for a caller that holds its rail motion packed and its outputs in
        arrays of its own (the vehicle FMU's buffers): the same step, bit for bit, with the
        outputs written in place instead of returned in a :class:`WheelForces`.

        Parameters
        ----------
        state, h, tol, max_iter, warm
            As :meth:`step`.
        rails
            End-of-step rail motion under each wheel, (n_wheels, 8), columns
            :data:`~vehicle_fmu.newton_kernel.RAIL_COLUMNS` [m, m/s, m/s², m/s, rad]; the
            rows of the wheels without ``on_rails`` are not read (rigid track there).
        on_rails
            Whether each wheel's rail motion is that of its row, bool (n_wheels,).
        ground_acc
            End-of-step ground acceleration in G [m/s²], (3,).
        force_out, floor_out, offset_out
            Receive the forces on the rails (n_wheels, 3) [N] (``WheelForces.force``), the
            floor accelerations (n_floor, 2) [m/s²] (``WheelForces.floor_acceleration``) and
            the wheelsets' lateral positions relative to the rails (n_wheelsets,) [m]
            (:meth:`wheelset_lateral_position` of the end-of-step state), written only
            when the step succeeds.

        Returns
        -------
        VehicleState
            The end-of-step state.

        Raises
        ------
        VehicleStepError
            If Newton's method does not converge (the outputs are left as they were).
        """
        if not h > 0:
            raise ValueError(f"step size must be positive, got {h!r}")
        rails = np.ascontiguousarray(rails, dtype=float)
        on_rails = np.ascontiguousarray(on_rails, dtype=bool)
        acc = np.zeros(3) if ground_acc is None else np.ascontiguousarray(ground_acc,
                                                                          dtype=float)
        self._check_step_into(rails, on_rails, acc, force_out, floor_out, offset_out)
        if not (self.compiled and self._compiled_path_intact()):
            # the model's own step (NumPy, or a step replaced to inject a failure, say)
            rail = RailKinematics.of_packed(np.where(on_rails[:, None], rails, 0.0))
            new, wheel = self.step(state, h, rail, acc, tol, max_iter, warm)
            force_out[...] = wheel.force
            floor_out[...] = wheel.floor_acceleration
            offset_out[...] = self.wheelset_lateral_position(new, rail)
            return new
        t0, k, t_new = step_time(state, h)
        a1, a2, bh, instant = self._instant_args(t_new, h, state.h_prev)

        def call(reuse: bool, start_qdd: NDArray, start_normal: NDArray) -> tuple:
            return bdf2_step_into(
                rails, on_rails, force_out, floor_out, offset_out, self._wheelset_y, state.q,
                state.qd, state.q_prev, state.qd_prev, start_qdd, start_normal,
                state.contact_lost_at, acc, a1, a2, bh, float(t_new), float(tol),
                int(max_iter), self._factors, self._pivots, reuse, *instant,
                *self._kernel_args)

        q, qd, qdd, normal, q_prev, qd_prev, lost, newly, _, _ = self._kernel_call(
            state, h, t_new, warm, call)
        if newly:
            _log_contact_loss(t_new, (normal <= 0.0) & np.isnan(state.contact_lost_at))
        return VehicleState.of_arrays(t_new, q, qd, qdd, normal, q_prev, qd_prev, float(h),
                                      t0, k, lost)

    def _step_numpy(self, state: VehicleState, geo: _Geometry, rail: RailKinematics,
                    acc: NDArray, a1: float, a2: float, bh: float, tol: float, max_iter: int,
                    t_new: float) -> tuple[NDArray, ...]:
        """The BDF2 step in NumPy (the reference of the compiled kernel): (q, q̇, q̈, N,
        creep forces, creepages)."""
        ind = self._ind
        vel_pred = a1 * state.qd[ind] + a2 * state.qd_prev[ind]
        pos_pred = a1 * state.q[ind] + a2 * state.q_prev[ind] + bh * vel_pred
        cg = self.geometry
        c_u, c_v, c_a = (cg.rail_offset(x) for x in (rail.u, rail.v, rail.a))
        x, normal, ev = self._newton_numpy(
            geo, rail, acc, pos_pred, vel_pred, bh, (c_u, c_v, c_a), state.qdd[ind].copy(),
            state.normal_force.copy(), tol, max_iter, t_new)
        # the last evaluation (increment below tol) gives the end-of-step forces
        q = self._coordinates(pos_pred + bh**2 * x, c_u)
        qd = self._coordinates(vel_pred + bh * x, c_v)
        qdd = self._coordinates(x, c_a)
        return q, qd, qdd, normal, ev.creep, ev.creepage

    def _instant_args(self, t_new: float, h: float,
                      h_prev: float) -> tuple[float, float, float, tuple]:
        """The BDF2 coefficients a1, a2, β·h of a step of size ``h`` after one of ``h_prev``
        [s] to the end time ``t_new`` [s], and :func:`newton_kernel.bdf2_step`'s arguments
        of that instant and step (:data:`~vehicle_fmu.newton_kernel.INSTANT_ARGS`: the
        frame-fixed loads and matrices of :meth:`_geometry_at`, the frame-fixed part of the
        Newton matrix of :func:`newton_kernel.newton_base`, the car body's frame), kept for
        the repeated steps to the same end time of a coupled macro step.

        Where the track is uniform around the bodies (:meth:`_uniform_instant`), only the
        arguments that depend on the frames' azimuth are formed anew."""
        key = (t_new, h, h_prev)
        cache = self._instant_cache
        entry = cache.get(key)
        if entry is None:
            a1, a2, bh = _bdf2_coefficients(h, h_prev)
            bh = float(bh)
            instant = self._uniform_instant(t_new, bh)
            if instant is None:
                instant = _INSTANT_ORDER(self._instant_named(self._geometry_at(t_new), bh))
            entry = (a1, a2, bh, instant)
            if len(cache) > 8:
                cache.clear()
            cache[key] = entry
        return entry

    def _instant_named(self, geo: _Geometry, bh: float) -> dict[str, NDArray]:
        """:data:`~vehicle_fmu.newton_kernel.INSTANT_ARGS` by name from the geometry of an
        instant and β·h [s] (C-contiguous arrays)."""
        contiguous = np.ascontiguousarray
        data, loads, frames = self._kernel_data, geo.loads, geo.frames
        stiffness0, damping0 = contiguous(geo.stiffness0), contiguous(geo.damping0)
        base_jac, base_lower = newton_base(
            stiffness0, damping0, bh, data["t_rows"], data["t_cols"], data["t_vals"],
            contiguous(self._newton_constants[0]), data["normal_scaled"])
        car = self._floor_points.car
        if car >= 0:
            car_frame = (contiguous(frames.omega[car]), contiguous(frames.omega_rate[car]),
                         contiguous(frames.rotation[car]))
        else:  # no floor points: the kernel does not read them
            car_frame = (np.zeros(3), np.zeros(3), np.eye(3))
        return dict(
            yaw_rate=contiguous(geo.yaw_rate), force0=contiguous(geo.force0),
            ground=contiguous(geo.ground), stiffness0=stiffness0, damping0=damping0,
            xq=contiguous(geo.creep_q), frame_rate=contiguous(loads.frame_rate),
            inertia=contiguous(loads.inertia),
            spin_momentum=contiguous(loads.spin_momentum, dtype=float),
            base_jac=base_jac, base_lower=base_lower, car_omega=car_frame[0],
            car_omega_rate=car_frame[1], car_rotation=car_frame[2])

    def _uniform_instant(self, t_new: float, bh: float) -> tuple | None:
        """:data:`~vehicle_fmu.newton_kernel.INSTANT_ARGS` (in order) at ``t_new`` [s] while
        the track is uniform from _DS behind the last body to _DS ahead of the first
        (``None`` elsewhere).

        On a tangent or a circular arc the bodies' frames at two instants differ by a
        rotation about the vertical: every argument expressed in them (loads, suspension,
        Newton matrix, yaw rates, the car body's Ω and Ω') has the same value bit for bit,
        since curvature and cant are the segment's constants and the gravity terms use
        only the frames' vertical row (0, −sin φ, cos φ). Only the ground-acceleration
        coupling −m·Rᵀ and the car body's rotation depend on the azimuth; they are formed
        from the frames alone, with the test of the track and the frames, in one compiled
        call (:func:`~vehicle_fmu.instant_kernel.uniform_instants` for this vehicle alone:
        the values of :meth:`TrackLine.uniform_frames` and
        :func:`~vehicle_fmu.inertia.ground_on_dof`, bit for bit). The other arguments are
        those of the first instant with the same curvature, cant and β·h."""
        front, speed, t, offset, dof, mass, car, uniform, curvature, cant = \
            self._uniform_instant_inputs
        t[0] = t_new
        ground = np.empty((1, dof.shape[1], 3))
        car_rotation = np.empty((1, 3, 3))  # new arrays: a kept instant holds them
        uniform_instants(front, speed, t, offset, _DS, *self.track.kernel_tables, dof, mass,
                         car, uniform, curvature, cant, ground, car_rotation)
        if not uniform[0]:
            return None
        args = self._uniform_fixed(t_new, float(curvature[0]), float(cant[0]), bh).copy()
        args[_GROUND_ARG] = ground[0]
        if car[0] >= 0:
            args[_CAR_ROTATION_ARG] = car_rotation[0]
        return tuple(args)

    @cached_property
    def _uniform_instant_inputs(self) -> tuple[NDArray, ...]:
        """:func:`~vehicle_fmu.instant_kernel.uniform_instants`' per-vehicle arrays for this
        vehicle alone (:func:`uniform_instant_vehicles`; the end time ``t`` (1,) set at each
        call) and its outputs ``uniform``, ``curvature`` and ``cant`` (1,)."""
        front, speed, offset, dof, mass, car = uniform_instant_vehicles([self])
        return (front, speed, np.zeros(1), offset, dof, mass, car, np.zeros(1, dtype=bool),
                np.zeros(1), np.zeros(1))

    def _uniform_fixed(self, t_new: float, curvature: float, cant: float,
                       bh: float) -> list:
        """:data:`~vehicle_fmu.newton_kernel.INSTANT_ARGS` (in order, a list the caller
        copies before changing it) of the first instant on uniform track of ``curvature``
        [1/m] and ``cant`` [rad] with β·h = ``bh`` [s] (formed at ``t_new`` [s] when there
        was none): those of every such instant but the two that depend on the azimuth
        (:meth:`_uniform_instant`). The same list object while it is kept."""
        key = (curvature, cant, bh)
        fixed = self._uniform_cache.get(key)
        if fixed is None:
            fixed = list(_INSTANT_ORDER(self._instant_named(self._geometry_at(t_new), bh)))
            if len(self._uniform_cache) > 16:
                self._uniform_cache.clear()
            self._uniform_cache[key] = fixed
        return fixed

    def _newton_numpy(self, geo: _Geometry, rail: RailKinematics, acc: NDArray,
                      pos_pred: NDArray, vel_pred: NDArray, bh: float,
                      rail_offsets: tuple[NDArray, NDArray, NDArray], x: NDArray,
                      normal: NDArray, tol: float, max_iter: int,
                      t_new: float) -> tuple[NDArray, NDArray, _Evaluation]:
        """The Newton iteration of :meth:`step` in NumPy (the reference of the compiled
        kernel, :func:`newton_kernel.newton_step`: the matrix kept while the increments fall
        by :data:`~vehicle_fmu.newton_kernel.REFRESH_RATE` or more): (x, N, last
        evaluation)."""
        c_u, c_v, c_a = rail_offsets
        red = self._reduction
        n_w = self.n_wheels
        weight = self.layout.mass.sum() * self.gravity
        rigid = self.contact == "rigid"
        n_x = len(x)
        reduced_mass, normal_of_x, normal_scaled = self._newton_constants
        full = np.empty((n_x + n_w, n_x + n_w))
        factors, last = None, np.inf  # Newton's matrix kept while it serves (REFRESH_RATE)
        for iteration in range(max_iter):
            q = self._coordinates(pos_pred + bh**2 * x, c_u)
            qd = self._coordinates(vel_pred + bh * x, c_v)
            qdd = self._coordinates(x, c_a)
            ev = self._evaluate(q, qd, geo, rail, acc, normal)
            residual = red.T @ (self.mass * qdd - ev.force)
            if factors is None:
                d_dx = (bh * ev.d_dqd + bh**2 * ev.d_dq) @ red
                jac = reduced_mass + red.T @ d_dx
                if rigid:
                    full[:n_x, :n_x] = jac
                    full[:n_x, n_x:] = -red.T @ ev.d_dnormal
                    full[n_x:, :n_x] = -normal_of_x - normal_scaled @ d_dx
                    full[n_x:, n_x:] = np.eye(n_w) + normal_scaled @ ev.d_dnormal
                factors = scipy.linalg.lu_factor(full if rigid else jac)
            if rigid:
                # unknowns (x, N): N − S_N(q̈ − M⁻¹F) = 0 alongside the reduced equations
                res_n = normal - self._multipliers(qdd, ev.force)
                sol = scipy.linalg.lu_solve(factors, -np.concatenate([residual, res_n]))
                dx, dn = sol[:n_x], sol[n_x:]
                normal = normal + dn
                change = np.max(np.abs(dn)) if n_w else 0.0
            else:
                dx = scipy.linalg.lu_solve(factors, -residual)
                change = 0.0
            x = x + dx
            increment = bh**2 * np.max(np.abs(dx))
            log.debug("iteration %d: increment %.3e, normal change %.3e", iteration, increment,
                      change)
            if increment < tol and change < 1e-8 * weight:
                break
            if increment > REFRESH_RATE * last:
                factors = None
            last = increment
        else:
            raise VehicleStepError(t_new, "increment", float(increment))
        if not rigid:
            normal = ev.normal
        return x, normal, ev

    def wheelset_lateral_position(self, state: VehicleState,
                                  rail: RailKinematics | None = None) -> NDArray:
        """Lateral position [m] of each wheelset relative to the rails under it, shape
        (n_wheelsets,), from the front: its y coordinate in T (from the track centre line,
        positive left) less the mean lateral rail displacement u_y of its two wheels
        (``rail``, as in :meth:`step`; ``None``: rigid rails).

        The model has no flange (knife-edge rails, pure cones): nothing bounds this value,
        whereas a real wheel touches the rail with its flange after a clearance of a few
        millimetres a side (about 3–9 mm). It measures how far the model runs from the wheel
        it stands for.
        """
        y = state.q[self._wheelset_y]
        return y if rail is None else _off_rails(y, np.asarray(rail.u)[:, 0])

    def wheelset_lateral_positions(self, q: NDArray, rail_uy: NDArray | None) -> NDArray:
        """:meth:`wheelset_lateral_position` of coordinates ``q`` (..., n_dof) [m, rad] over
        the rails' lateral displacements ``rail_uy`` (..., n_wheels) [m] (``None``: rigid
        rails), for one state or a stack of them (leading axes): (..., n_wheelsets) [m]."""
        y = q[..., self._wheelset_y]
        return y if rail_uy is None else _off_rails(y, rail_uy)

    def wheel_forces(self, state: VehicleState, rail: RailKinematics | None = None,
                     ground_acc: ArrayLike | None = None) -> WheelForces:
        """The wheel forces of a state (e.g. the equilibrium) with its stored normal forces."""
        rail = RailKinematics.zeros(self.n_wheels) if rail is None else rail
        acc = np.zeros(3) if ground_acc is None else np.asarray(ground_acc, dtype=float)
        geo = self._geometry_at(state.t)
        ev = self._evaluate(state.q, state.qd, geo, rail, acc, state.normal_force)
        return self._outputs(state, geo, ev.creep, ev.creepage, acc)

    def _outputs(self, state: VehicleState, geo: _Geometry, creep: NDArray, creepage: NDArray,
                 ground_acc: NDArray) -> WheelForces:
        """Wheel forces and floor accelerations of an end-of-step state, with the creep forces
        and creepages (n_wheels, 3) of its last evaluation."""
        floor = self._floor_points.acceleration(geo.frames, state, ground_acc)
        return wheel_outputs(self.geometry, state, creep, creepage, self._static_loads, floor)


def _off_rails(y: NDArray, rail_uy: NDArray) -> NDArray:
    """Wheelset lateral positions ``y`` (..., nws) [m] less the mean lateral displacement of
    the rails under each wheelset's two wheels, ``rail_uy`` (..., 2·nws) [m]."""
    return y - 0.5 * (rail_uy[..., 0::2] + rail_uy[..., 1::2])


COMPILED_METHODS = ("step", "_step_compiled", "_instant_args", "_kernel_call",
                    "_uniform_instant", "_uniform_fixed", "body_arc_lengths")
"""The methods of :meth:`VehicleModel.step`'s compiled path (:data:`COMPILED_STEP_PATH`)."""

COMPILED_STEP_PATH: dict[str, object] = {
    **{name: vars(VehicleModel)[name] for name in COMPILED_METHODS},
    "bdf2_step": bdf2_step, "step_time": step_time}
"""The compiled path of :meth:`VehicleModel.step` as defined here: its methods, and the
module functions it calls. :class:`vehicle_fmu.batch.VehicleBatch` reproduces this path and
stands in for a step only while it is unchanged (recorded with the class, so that a later
replacement, a test injecting a failure, is seen whatever was imported first)."""

_COMPILED_PATH_METHODS = tuple((name, COMPILED_STEP_PATH[name]) for name in COMPILED_METHODS)
_COMPILED_PATH_KERNEL = COMPILED_STEP_PATH["bdf2_step"]
_COMPILED_PATH_TIME = COMPILED_STEP_PATH["step_time"]

