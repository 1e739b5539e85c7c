"""Steps of several vehicles in one compiled call (:func:`newton_kernel.bdf2_steps`).

A solver that steps many vehicles to the same end time with rail motions it knows all at
once (the monolithic solver, :mod:`cosim.monolithic`) calls :meth:`VehicleBatch.step`
instead of :meth:`VehicleModel.step` per vehicle. Each vehicle's step is the same call of
:func:`~vehicle_fmu.newton_kernel.bdf2_step` with the same arguments, so its results are
those of ``VehicleModel.step``, bit for bit; what the batch saves is the Python around each
call (the dispatcher's 80 arguments, the state and force objects of every iteration).
A repeated step of the same start states under a corrected rail motion may instead start
warm (``VehicleBatch.step(..., warm=True)``): from the last results and Newton factors, to
the same tolerance instead of the same bits, in about a third of the time.

Units and frames are those of :meth:`VehicleModel.step`: rail motion at the end of the step
under each wheel in the track frame T [m, m/s, m/s², rad], ground acceleration in G
[m/s²], times [s].
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from vehicle_fmu import model as vehicle_model
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.instant_kernel import uniform_instants
from vehicle_fmu.model import (
    VehicleModel,
    _bdf2_coefficients,
    _log_contact_loss,
    step_time,
    uniform_instant_vehicles,
)
from vehicle_fmu.newton_kernel import bdf2_steps, typed_list
from vehicle_fmu.state import VehicleState, WheelForces
from vehicle_fmu.track import TrackLine

__all__ = ["BatchOutputs", "BatchStep", "VehicleBatch", "reproduces_model_step"]

_METHODS = vehicle_model.COMPILED_METHODS
"""The methods of :data:`~vehicle_fmu.model.COMPILED_STEP_PATH` a vehicle must not replace."""
_METHOD_SET = frozenset(_METHODS)
_class_methods = operator.itemgetter(*_METHODS)
"""The class dictionary's entries of :data:`_METHODS`, in their order, as one tuple."""
_PATH = vehicle_model.COMPILED_STEP_PATH
_PATH_METHODS = tuple(_PATH[name] for name in _METHODS)
"""The compiled path's functions of :data:`_METHODS`, in their order."""

_WRAPPERS: dict[type, object] = {}
"""Classes whose own ``step`` returns :meth:`VehicleModel.step`'s results, with that
function (:func:`reproduces_model_step`)."""


def reproduces_model_step(cls: type) -> type:
    """Class decorator: ``cls``'s own ``step`` returns :meth:`VehicleModel.step`'s results
    and raises on its failures (a wrapper that only renames errors, say), so a batch may
    stand in for it. The function is recorded as it is now: replacing it later takes the
    class out of the batch."""
    _WRAPPERS[cls] = vars(cls)["step"]
    return cls


class BatchOutputs(NamedTuple):
    """What :func:`~vehicle_fmu.newton_kernel.bdf2_steps` returns, by name: per vehicle (the
    leading axis) the end-of-step state's arrays, contact flags, wheel forces and indices,
    creepages, floor accelerations and the Newton iterations and last increment."""

    q: NDArray
    qd: NDArray
    qdd: NDArray
    normal: NDArray
    lost: NDArray
    lost_out: NDArray
    newly_lost: NDArray
    in_contact: NDArray
    force: NDArray
    indices: NDArray
    creepage: NDArray
    floor: NDArray
    iterations: NDArray
    increment: NDArray


class BatchStep:
    """The end-of-step results of a :meth:`VehicleBatch.step`: stacked arrays, and each
    vehicle's :class:`VehicleState` and :class:`WheelForces` built on demand (row views of
    them; not to be written to).

    Attributes
    ----------
    arrays
        The stacked outputs (:class:`BatchOutputs`).
    n_vehicles
        The vehicles' count nv.
    forces
        The forces of every wheel on the rails, vehicle after vehicle, (nv·nw, 3) [N], T
        components (``WheelForces.force`` of each vehicle, stacked).
    """

    def __init__(self, start: _Start, arrays: BatchOutputs) -> None:
        self._start = start
        self.arrays = arrays
        self.n_vehicles, n_wheels = arrays.normal.shape
        self.forces = arrays.force.reshape(self.n_vehicles * n_wheels, 3)
        self._states: list[VehicleState | None] = [None] * self.n_vehicles

    def state(self, m: int) -> VehicleState:
        """Vehicle m's end-of-step state (one object per vehicle)."""
        state = self._states[m]
        if state is None:
            s, a = self._start, self.arrays
            state = self._states[m] = VehicleState.of_arrays(
                float(s.t_new[m]), a.q[m], a.qd[m], a.qdd[m], a.normal[m], s.q0[m], s.qd0[m],
                s.h, float(s.t0[m]), int(s.k[m]), a.lost[m])
        return state

    def stacked_states(self, states: Sequence[VehicleState]) -> tuple | None:
        """``(q, q̇, q_prev, q̇_prev, q̈, N, lost)`` stacked (nv, ...) when ``states`` are this
        step's end-of-step states, each the object :meth:`state` gave (the arrays they are
        rows of); ``None`` otherwise."""
        if len(states) != len(self._states) or any(
                a is not b for a, b in zip(states, self._states, strict=True)):
            return None
        a = self.arrays
        return a.q, a.qd, self._start.q0, self._start.qd0, a.qdd, a.normal, a.lost

    def wheel_forces(self, m: int) -> WheelForces:
        """Vehicle m's end-of-step wheel forces and indices."""
        a = self.arrays
        return WheelForces.of_arrays(float(self._start.t_new[m]), a.force[m], a.indices[m, 0],
                                     a.indices[m, 1], a.indices[m, 2], a.indices[m, 3],
                                     a.in_contact[m], a.lost_out[m], a.creepage[m],
                                     a.floor[m])


def _same(a: object, b: object) -> bool:
    """Whether ``a`` and ``b`` are arrays of one type, dtype, shape and bits (a signed zero
    or a NaN's payload included)."""
    return (type(a) is np.ndarray and type(b) is np.ndarray and a.dtype == b.dtype
            and a.shape == b.shape and a.flags.c_contiguous == b.flags.c_contiguous
            and a.tobytes() == b.tobytes())


def shared_arrays(args: tuple, like: tuple) -> tuple:
    """``args`` with each array equal to the one in its place of ``like`` (type, dtype,
    shape, contiguity and bits) replaced by that one; the others as they are.

    The compiled steps only read their constant and instant arguments, so vehicles of one
    kind (ten of them in the paper case, every constant array equal) can share one copy:
    one vehicle's arrays instead of ten in the caches between the bridge's steps (the
    compiled batch call about 5 % faster in the paper case), the same numbers."""
    return tuple(b if _same(a, b) else a for a, b in zip(args, like, strict=True))


class _UniformTrack:
    """The vehicles of a batch on one track line, and their instants' arguments as the
    typed list the compiled steps take, kept from one instant to the next.

    Where the track is uniform around a vehicle, two of its instant's arguments change from
    one instant to the next (:meth:`VehicleModel._uniform_instant`): one compiled call
    (:func:`~vehicle_fmu.instant_kernel.uniform_instants`) writes them for every vehicle
    into arrays the list's tuples hold, and a vehicle's tuple is made anew only when it
    comes onto another stretch (other curvature, cant or β·h) or off uniform track (there
    its own :meth:`VehicleModel._instant_args` each instant). A call with every vehicle on
    the stretch of the last call and the same step sizes goes no further than that compiled
    call (the paper case's usual instant). The values are those of each vehicle's own
    ``_instant_args``, bit for bit. Build with :meth:`of`.
    """

    def __init__(self, vehicles: Sequence[VehicleModel]) -> None:
        self._line = vehicles[0].track.kernel_tables
        (self._front, self._speed, self._offset, self._dof, self._mass,
         self._car) = uniform_instant_vehicles(vehicles)
        nv = len(vehicles)
        self._ground = np.zeros((nv, self._dof.shape[1], 3))
        self._car_rotation = np.zeros((nv, 3, 3))
        self._fixed: list[list | None] = [None] * nv
        """Per vehicle the list of :meth:`VehicleModel._uniform_fixed` its tuple in
        ``_list`` was made from (None: made otherwise)."""
        self._first: dict[tuple[float, float, float], list] = {}
        """Per (curvature, cant, β·h) the arguments of the first vehicle's uniform instant,
        whose arrays the others' equal ones share (:func:`shared_arrays`)."""
        self._items: list[tuple | None] = [None] * nv
        """Per vehicle the tuple of its instant's arguments in ``_list``."""
        self._list = None
        self._stretch: tuple | None = None
        """(h, h_prev, curvature, cant, a1, a2, β·h) of the last call when every vehicle
        was on uniform track with its tuple made from its uniform instant: a call with the
        same values has nothing to make (:meth:`instants`)."""

    @classmethod
    def of(cls, vehicles: Sequence[VehicleModel]) -> _UniformTrack | None:
        """For vehicles on one :class:`~vehicle_fmu.track.TrackLine` (the class itself)
        with the same number of bodies; ``None`` otherwise (each forms its own)."""
        track = vehicles[0].track
        if type(track) is not TrackLine or any(v.track is not track for v in vehicles):
            return None
        if len({v.layout.n_bodies for v in vehicles}) != 1:
            return None
        return cls(vehicles)

    def instants(self, vehicles: Sequence[VehicleModel], t_new: NDArray, h: float,
                 h_prev: Sequence[float]) -> tuple[NDArray, NDArray, NDArray, object]:
        """The BDF2 coefficients a1, a2, β·h (nv,) and the typed list of the instants'
        arguments of each vehicle's ``_instant_args(t_new[m], h, h_prev[m])``. The list
        is the same object at every call and holds this call's values until the next."""
        nv = len(vehicles)
        uniform = np.zeros(nv, dtype=bool)
        curvature, cant = np.empty(nv), np.empty(nv)
        uniform_instants(self._front, self._speed, t_new, self._offset, vehicle_model._DS,
                         *self._line, self._dof, self._mass, self._car, uniform, curvature,
                         cant, self._ground, self._car_rotation)
        kept, h_prev = self._stretch, tuple(h_prev)
        if (kept is not None and uniform.all() and kept[0] == h and kept[1] == h_prev
                and np.array_equal(kept[2], curvature) and np.array_equal(kept[3], cant)):
            # every vehicle on the stretch of its last call: each tuple holds the arrays
            # of the same uniform instant (the call above rewrote the two that move on),
            # so the loop below would make none
            return kept[4].copy(), kept[5].copy(), kept[6].copy(), self._list
        self._stretch = None
        a1, a2, bh = np.empty(nv), np.empty(nv), np.empty(nv)
        coefficients: dict[float, tuple[float, float, float]] = {}
        made: dict[int, tuple] = {}
        fixed_now = list(self._fixed)
        for m, v in enumerate(vehicles):
            t = float(t_new[m])
            if not uniform[m]:
                a1[m], a2[m], bh[m], made[m] = v._instant_args(t, h, h_prev[m])
                fixed_now[m] = None
                continue
            c = coefficients.get(h_prev[m])
            if c is None:
                first, second, step = _bdf2_coefficients(h, h_prev[m])
                c = coefficients[h_prev[m]] = (first, second, float(step))
            a1[m], a2[m], bh[m] = c
            key = (float(curvature[m]), float(cant[m]), c[2])
            fixed = v._uniform_fixed(t, *key)
            if fixed is not fixed_now[m]:
                if key not in self._first and len(self._first) >= 16:
                    self._first.clear()
                reference = self._first.setdefault(key, fixed)
                args = list(shared_arrays(tuple(fixed), tuple(reference)))
                args[vehicle_model._GROUND_ARG] = self._ground[m]
                if self._car[m] >= 0:
                    args[vehicle_model._CAR_ROTATION_ARG] = self._car_rotation[m]
                made[m] = tuple(args)
                fixed_now[m] = fixed
        if made:  # built anew in one compiled call (setting an item would compile one)
            items = list(self._items)
            for m, item in made.items():
                items[m] = item
            self._list = typed_list(tuple(items))
            self._items = items
        self._fixed = fixed_now
        if uniform.all():
            self._stretch = (h, h_prev, curvature, cant, a1.copy(), a2.copy(), bh.copy())
        return a1, a2, bh, self._list


class _Start:
    """The start states of one batch of steps, stacked, with the arguments of their
    instant (kept while the same states are stepped again)."""

    def __init__(self, vehicles: Sequence[VehicleModel], states: Sequence[VehicleState],
                 h: float, last: BatchStep | None = None,
                 track: _UniformTrack | None = None) -> None:
        self.states, self.h = states, float(h)
        times = [step_time(s, h) for s in states]
        self.t0 = np.array([t[0] for t in times])
        self.k = np.array([t[1] for t in times], dtype=np.int64)
        self.t_new = np.array([t[2] for t in times])
        if track is None:
            args = [v._instant_args(float(t), h, s.h_prev)
                    for v, s, t in zip(vehicles, states, self.t_new, strict=True)]
            self.a1 = np.array([a[0] for a in args], dtype=float)
            self.a2 = np.array([a[1] for a in args], dtype=float)
            self.bh = np.array([a[2] for a in args], dtype=float)
            self.instants = typed_list(tuple(a[3] for a in args))
        else:  # the track's list, valid while this is the batch's start
            self.a1, self.a2, self.bh, self.instants = track.instants(
                vehicles, self.t_new, float(h), [s.h_prev for s in states])
        stacked = None if last is None else last.stacked_states(states)
        if stacked is None:  # states from elsewhere: stacked here
            stacked = tuple(np.stack([getattr(s, name) for s in states])
                            for name in ("q", "qd", "q_prev", "qd_prev", "qdd", "normal_force",
                                         "contact_lost_at"))
        (self.q0, self.qd0, self.q_prev, self.qd_prev, self.qdd0, self.normal0,
         self.lost0) = stacked


class VehicleBatch:
    """Several compiled vehicle models stepped together.

    Build with :meth:`of`, which returns ``None`` for vehicles that cannot share a call
    (a model without the compiled step, or models whose kernel arguments differ in type or
    whose DOF, wheel or floor-point counts differ).

    Parameters
    ----------
    vehicles
        The models, in the order of their rows.
    """

    def __init__(self, vehicles: Sequence[VehicleModel]) -> None:
        self.vehicles = list(vehicles)
        first = self.vehicles[0]
        self.n_dof, self.n_wheels = first.n_dof, first.n_wheels
        self._constants = typed_list(tuple(shared_arrays(v._kernel_args, first._kernel_args)
                                           for v in self.vehicles))
        self._start: _Start | None = None
        self._last: BatchStep | None = None
        self._blank: BatchOutputs | None = None
        size = first.factor_size
        self._factors = np.empty((len(self.vehicles), size, size))
        self._pivots = np.empty((len(self.vehicles), size), dtype=np.int64)
        self._factored = np.zeros(len(self.vehicles), dtype=bool)
        """The vehicles whose rows of ``_factors`` are of a step from ``_start``."""
        self._same_wheelsets = all(np.array_equal(v._wheelset_y, first._wheelset_y)
                                   for v in self.vehicles)
        self._track = _UniformTrack.of(self.vehicles)

    @classmethod
    def of(cls, vehicles: Sequence[VehicleModel]) -> VehicleBatch | None:
        """The batch of ``vehicles``, or ``None`` when they cannot be stepped in one call
        (see the class docstring) or there are none."""
        if not vehicles or not all(isinstance(v, VehicleModel) and v.compiled
                                   for v in vehicles):
            return None
        types = {numba.typeof(v._kernel_args) for v in vehicles}
        shapes = {(v.n_dof, v.n_wheels, v._kernel_data["floor_arms"].shape[0])
                  for v in vehicles}
        if len(types) != 1 or len(shapes) != 1:
            return None
        return cls(vehicles)

    def reproduces_steps(self) -> bool:
        """Whether each vehicle's step is still the one the batch reproduces: compiled, with
        the compiled path of :meth:`VehicleModel.step` as the model module defined it
        (:data:`~vehicle_fmu.model.COMPILED_STEP_PATH`: the methods ``step``,
        ``_step_compiled``, ``_instant_args``, ``_kernel_call`` and the module functions they
        call), none
        replaced on an instance or overridden by a class of its hierarchy, except a
        ``step`` recorded by :func:`reproduces_model_step` (every such class in the method
        resolution order). A caller whose vehicles' step has been replaced (a test injecting
        failures, say) steps them one by one."""
        try:  # the class's methods, looked up at once (asked at every monolithic step)
            methods = _class_methods(vars(VehicleModel))
        except KeyError:  # one deleted
            return False
        if not all(map(operator.is_, methods, _PATH_METHODS)) or (
                vehicle_model.bdf2_step is not _PATH["bdf2_step"]
                or vehicle_model.step_time is not _PATH["step_time"]):
            return False
        for v in self.vehicles:
            if not v.compiled or not _METHOD_SET.isdisjoint(vars(v)):
                return False
        for cls in {type(v) for v in self.vehicles}:  # each class once
            for klass in cls.__mro__:
                if klass is VehicleModel:
                    break
                own = vars(klass)
                if _METHOD_SET.isdisjoint(own):
                    continue
                if not (_METHOD_SET.intersection(own) == {"step"}
                        and _WRAPPERS.get(klass) is own["step"]):
                    return False
        return True

    def step(self, states: Sequence[VehicleState], h: float, rails: NDArray,
             ground_acc: NDArray, stepped: NDArray | None = None,
             previous: BatchStep | None = None, tol: float = 1e-10,
             max_iter: int = 30, warm: bool = False) -> BatchStep:
        """Every vehicle's :meth:`VehicleModel.step` from ``states`` over ``h`` [s].

        Parameters
        ----------
        states
            One start state a vehicle. Stepping the same sequence object again (a new rail
            motion) reuses its stacked arrays and instant arguments.
        h
            Step size [s] > 0.
        rails
            End-of-step rail motion under every wheel, vehicle after vehicle, (nv·nw, 8),
            columns :data:`~vehicle_fmu.newton_kernel.RAIL_COLUMNS` [m, m/s, m/s², m/s,
            rad].
        ground_acc
            End-of-step ground acceleration in G [m/s²], (3,).
        stepped
            Mask (nv,) of the vehicles to step; the others keep their results in
            ``previous`` (a step of the same ``states`` and ``h``). Default: all.
        tol, max_iter
            As :meth:`VehicleModel.step`.
        warm
            With ``previous`` a step of the same ``states`` and ``h``: each vehicle stepped
            starts from its result in ``previous`` with the Newton factors of its last step
            from these states (:meth:`VehicleModel.step`'s ``warm``), and agrees with its own
            step to ``tol`` instead of bit for bit. A warm step that does not converge is
            taken again from scratch.

        Raises
        ------
        ValueError
            ``h`` not positive, or arrays of the wrong shape.
        VehicleStepError (or the model's own error)
            A vehicle's Newton iteration did not converge: that vehicle's
            :meth:`VehicleModel.step` is called again with the same arguments, so the error
            is the one its own step raises (a subclass's too).
        """
        if not h > 0:
            raise ValueError(f"step size must be positive, got {h!r}")
        nv, nw = len(self.vehicles), self.n_wheels
        rails = np.ascontiguousarray(rails, dtype=float)
        acc = np.ascontiguousarray(ground_acc, dtype=float)
        if len(states) != nv or rails.shape != (nv * nw, 8) or acc.shape != (3,):
            raise ValueError(f"need {nv} states, rails of shape ({nv * nw}, 8) and a ground "
                             f"acceleration of shape (3,); got {len(states)}, {rails.shape} "
                             f"and {acc.shape}")
        start = self._start
        if start is None or start.states is not states or start.h != h:
            # no start kept while the new one is formed: the instants' arrays it shares with
            # the one before are overwritten first, so a failed start leaves none to reuse
            self._start = None
            self._factored[:] = False
            start = self._start = _Start(self.vehicles, states, h, self._last, self._track)
        if previous is None:
            stepped, arrays = np.ones(nv, dtype=bool), self._blank_outputs()
        else:
            stepped = (np.ones(nv, dtype=bool) if stepped is None
                       else np.asarray(stepped, dtype=bool))
            arrays = previous.arrays
        hot = stepped & self._factored
        if not (warm and previous is not None and previous._start is start):
            hot[:] = False
        try:
            out = self._call(start, stepped, rails, acc, tol, max_iter, arrays, hot)
        except np.linalg.LinAlgError:  # a singular matrix formed on the way
            if not hot.any():
                raise
            hot[:] = False
            out = self._call(start, stepped, rails, acc, tol, max_iter, arrays, hot)
        failed = out.iterations == 0  # (rows not stepped: those of converged steps)
        if failed.any():
            retry = stepped & hot & failed
            if retry.any():  # the kept factors did not serve: from scratch
                out = self._call(start, retry, rails, acc, tol, max_iter, out,
                                 np.zeros(nv, dtype=bool))
                failed = out.iterations == 0
            for m in np.flatnonzero(stepped & failed):
                self._raise_failure(int(m), states, h, rails, acc, float(out.increment[m]),
                                    tol, max_iter)
        if out.newly_lost.any():
            for m in np.flatnonzero(stepped & out.newly_lost):
                _log_contact_loss(float(start.t_new[m]),
                                  (out.normal[m] <= 0.0) & np.isnan(start.lost0[m]))
        self._last = BatchStep(start, out)
        return self._last

    def wheelset_lateral_positions(self, q: NDArray, rail_uy: NDArray) -> NDArray:
        """Each vehicle's :meth:`VehicleModel.wheelset_lateral_positions` of its row of
        ``q`` (nv, n_dof) over its row of ``rail_uy`` (nv, nw) [m]: (nv, n_wheelsets) [m],
        in one operation when the vehicles' wheelset coordinates are the same."""
        if self._same_wheelsets:
            return self.vehicles[0].wheelset_lateral_positions(q, rail_uy)
        return np.stack([v.wheelset_lateral_positions(q[m], rail_uy[m])
                         for m, v in enumerate(self.vehicles)])

    def _call(self, start: _Start, stepped: NDArray, rails: NDArray, acc: NDArray,
              tol: float, max_iter: int, previous: BatchOutputs, warm: NDArray
              ) -> BatchOutputs:
        """One call of the compiled steps; the factors of the vehicles it steps are of
        ``start`` once it has returned."""
        self._factored &= ~stepped
        out = BatchOutputs(*bdf2_steps(
            stepped, start.q0, start.qd0, start.q_prev, start.qd_prev, start.qdd0,
            start.normal0, start.lost0, rails, acc, start.a1, start.a2, start.bh, start.t_new,
            float(tol), int(max_iter), start.instants, self._constants, tuple(previous),
            self._factors, self._pivots, warm))
        self._factored |= stepped
        return out

    def _blank_outputs(self) -> BatchOutputs:
        """Output arrays of the right shapes, for a call that steps every vehicle."""
        if self._blank is None:
            nv, n, nw = len(self.vehicles), self.n_dof, self.n_wheels
            floor = self.vehicles[0]._kernel_data["floor_arms"].shape[0]
            self._blank = BatchOutputs(
                np.zeros((nv, n)), np.zeros((nv, n)), np.zeros((nv, n)), np.zeros((nv, nw)),
                np.zeros((nv, nw)), np.zeros((nv, nw)), np.zeros(nv, dtype=bool),
                np.zeros((nv, nw), dtype=bool), np.zeros((nv, nw, 3)), np.zeros((nv, 4, nw)),
                np.zeros((nv, nw, 3)), np.zeros((nv, floor, 2)), np.zeros(nv, dtype=np.int64),
                np.zeros(nv))
        return self._blank

    def _raise_failure(self, m: int, states: Sequence[VehicleState], h: float,
                       rails: NDArray, acc: NDArray, increment: float, tol: float,
                       max_iter: int) -> None:
        """Raise vehicle m's own step error (its step repeated with the same arguments); a
        RuntimeError if that step converges (the batch would not have stood in for it)."""
        rail = RailKinematics.of_packed(rails[m * self.n_wheels:(m + 1) * self.n_wheels])
        self.vehicles[m].step(states[m], h, rail, acc, tol=tol, max_iter=max_iter)
        raise RuntimeError(f"vehicle {m}: its batched step to t = {self._start.t_new[m]:.6g} s "
                           f"did not converge (increment {increment:.3e}) but its own step "
                           "did: the batch does not reproduce its step")
