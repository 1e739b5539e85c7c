"""FMI 2.0 co-simulation slave of a railway vehicle (pythonfmu), delegating to
:mod:`vehicle_fmu`.

Variables (``docs/interface.md``): per wheel k = 1..8 the outputs
``wheel[k].s/v/track/y/Fx/Fy/Fz/on_bridge`` and inputs ``wheel[k].uy/uz/vy/vz/ay/az`` with
the optional ``wheel[k].vx/yaw`` (interface 1.1);
``ground.a_east/a_north/a_up``; monitors ``body.z/az``, ``floor.ay/az`` (floor centre),
``floor[p].ay/az`` (p = 1, 2, 3: above the front bogie, the centre, above the rear bogie;
lateral y_T and vertical z_T [m/s²]) and ``wheelset[w].dy`` (w = 1..4 from the front: the
wheelset's lateral position relative to the rails under it [m],
:meth:`VehicleModel.wheelset_lateral_position`). Inputs set before ``do_step(t, h)`` are
the values at t + h. The Boolean parameter ``warm_steps`` (default false) lets a step
repeated from a restored state start from the last step's solution and Newton factors
(:meth:`VehicleModel.step`'s ``warm``): results then agree with a first step to the Newton
tolerance instead of bit for bit.
Arc lengths on the interface are measured along the track from the bridge start; the
modelled line is a circular arc (or a straight line) of ``line_length`` whose bridge starts
``approach_length`` (reference arc length) after its origin.

The input and output buffers are views of one contiguous block (:class:`BufferBlock`), so a
request for variables of one type is one index of one array. FMU state: the vehicle state (a
value: the model never changes its arrays in place, a step returns a new one) and a copy of
the block; restoring copies it back in place, so one saved state can be restored any number
of times. Serialised with pickle
(:class:`vehicle_fmu.slave_state.SlaveStates`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

try:  # inside an FMU: an identical installed copy of the physics keeps its compiled cache
    from cosim_fmu_packages import code_conflict, prefer_installed
except ImportError:  # imported from the source tree
    code_conflict = None
else:
    prefer_installed(["vehicle_fmu"])

from vehicle_fmu.array_variables import ArrayVariables
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.slave_state import SlaveStates, check_step_start
from vehicle_fmu.state import WheelForces
from vehicle_fmu.track import Alignment

N_WHEELS = 8
_OUT = ("s", "v", "y", "Fx", "Fy", "Fz")
_RAIL = ("uy", "uz", "vy", "vz", "ay", "az", "vx", "yaw")
_MONITORS = ("body.z", "body.az", "floor.ay", "floor.az")
_FLOOR_POINTS = 3  # floor[1..3]: above the front bogie, the centre, above the rear bogie
_WHEELSETS = N_WHEELS // 2  # wheelset[1..4].dy
_PAR = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
_IN = {"causality": Fmi2Causality.input, "variability": Fmi2Variability.continuous}
_OUT_C = {"causality": Fmi2Causality.output, "variability": Fmi2Variability.continuous}
_OUT_D = {"causality": Fmi2Causality.output, "variability": Fmi2Variability.discrete}
#: the buffers, attributes ``_<name>`` (never replaced, updated in place), by FMI type; in
#: the order a master asks for them, so that the outputs and the inputs are one slice each
_BUFFERS = {
    "real": (("out", (N_WHEELS, len(_OUT))), ("monitor", (len(_MONITORS),)),
             ("floor", (_FLOOR_POINTS, 2)), ("wheelset", (_WHEELSETS,)),
             ("rail", (N_WHEELS, len(_RAIL))), ("ground", (3,))),
    "integer": (("track_out", (N_WHEELS,)),),
    "boolean": (("on_bridge", (N_WHEELS,)),),
}


class _Instant:
    """What the slave derives from the wheels' contact points at one end time ``t`` [s].

    Attributes
    ----------
    on_bridge : ndarray of bool, shape (8,)
        Whether each wheel is on the bridge (its rail motion is taken from the inputs).
    outputs : ndarray, shape (8, 3)
        The outputs ``wheel[k].s`` (from the bridge start), ``.v``, ``.y`` [m, m/s, m].
    track : ndarray of int64, shape (8,)
        The outputs ``wheel[k].track``.
    """

    __slots__ = ("_mode", "on_bridge", "outputs", "t", "track")

    def __init__(self, t: float, outputs: np.ndarray, on_bridge: np.ndarray, count: int,
                 track: np.ndarray) -> None:
        self.t, self.outputs, self.on_bridge, self.track = t, outputs, on_bridge, track
        self._mode = "all" if count == N_WHEELS else "mixed" if count else "none"

    def rail_kinematics(self, rail: np.ndarray) -> RailKinematics:
        """The rail motion under the wheels from the input buffer ``rail`` (8, 8) (columns
        uy, uz, vy, vz, ay, az, vx, yaw), zero for the wheels off the bridge; new arrays,
        three contiguous (8, 2) blocks of one (3, 8, 2) array and the (8,) velocities along
        the track and yaws, rows of one (2, 8) array."""
        by_derivative = rail[:, :6].reshape(N_WHEELS, 3, 2).transpose(1, 0, 2)
        if self._mode == "all":
            motion = by_derivative.copy()
            extra = rail[:, 6:].T.copy()
        else:
            motion = np.zeros((3, N_WHEELS, 2))
            extra = np.zeros((2, N_WHEELS))
            if self._mode == "mixed":
                np.copyto(motion, by_derivative, where=self.on_bridge[None, :, None])
                np.copyto(extra, rail[:, 6:].T, where=self.on_bridge[None, :])
        return RailKinematics.trusted(motion[0], motion[1], motion[2], extra[0], extra[1])


class CosimVehicle(SlaveStates, ArrayVariables, Fmi2Slave):
    """Vehicle FMU: eight wheels over a :class:`~vehicle_fmu.model.VehicleModel` built in
    ``exit_initialization_mode`` from the parameters, starting in static equilibrium."""

    author = "cosim"
    description = "3D multibody railway vehicle running at constant speed on a curved track"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.vehicle, self.contact, self.conicity, self.creep_scale = "pioneer", "rigid", 0.05, 1.0
        self.speed, self.s_front0, self.vehicle_spacing = 33.33, 0.0, 25.0
        self.position_in_train, self.track = 1, 1
        self.friction, self.radius, self.cant, self.track_offset = 0.3, 750.0, 0.105, 0.0
        self.approach_length, self.bridge_length, self.line_length = 100.0, 207.0, 1000.0
        self.azimuth_bridge_start = 0.0
        self.warm_steps = False
        self._block = self._use_block(_BUFFERS)
        self._track_out[:] = 1
        self._buffers = self._block.memory  # the bytes of every buffer
        self._model = self._state = None
        self._start_time = 0.0  # fmi2SetupExperiment's startTime: the model clock's origin
        self._s_bridge = 0.0
        self._instant: _Instant | None = None
        self._failure = ""
        self._register()

    def _register(self) -> None:
        for name in ("vehicle", "contact"):
            self.register_variable(String(name, **_PAR))
        for name in ("position_in_train", "track"):
            self.register_variable(Integer(name, **_PAR))
        self.register_variable(Boolean("warm_steps", **_PAR))
        for name in ("speed", "s_front0", "vehicle_spacing", "friction", "conicity",
                     "creep_scale", "radius", "cant", "track_offset", "approach_length",
                     "bridge_length", "line_length", "azimuth_bridge_start"):
            self.register_variable(Real(name, **_PAR))
        for k in range(N_WHEELS):
            w = f"wheel[{k + 1}]"
            for c, q in enumerate(_OUT):
                self._array_var(Real, f"{w}.{q}", self._out, (k, c), _OUT_C)
            self._array_var(Integer, f"{w}.track", self._track_out, (k,), _OUT_D)
            self._array_var(Boolean, f"{w}.on_bridge", self._on_bridge, (k,), _OUT_D)
            for c, q in enumerate(_RAIL):
                self._array_var(Real, f"{w}.{q}", self._rail, (k, c), _IN)
        for c, q in enumerate(("a_east", "a_north", "a_up")):
            self._array_var(Real, f"ground.{q}", self._ground, (c,), _IN)
        for c, name in enumerate(_MONITORS):
            self._array_var(Real, name, self._monitor, (c,), _OUT_C)
        for p in range(_FLOOR_POINTS):
            for c, q in enumerate(("ay", "az")):
                self._array_var(Real, f"floor[{p + 1}].{q}", self._floor, (p, c), _OUT_C)
        for w in range(_WHEELSETS):
            self._array_var(Real, f"wheelset[{w + 1}].dy", self._wheelset, (w,), _OUT_C)

    def _array_var(self, kind: type, name: str, array: np.ndarray, index: tuple,
                   attrs: dict) -> None:
        """Register a variable read from (and, for non-outputs, written to) array[index]."""
        setter = None if attrs["causality"] is Fmi2Causality.output else (
            lambda v: array.__setitem__(index, v))
        var = kind(name, getter=lambda: array[index], setter=setter, **attrs)
        self.register_variable(var)
        # pythonfmu adds a setter writing the attribute named like the variable's last name
        # part when there is one (``wheel[k].track`` would set the parameter ``track``): an
        # output keeps none, so that fmi2Set* on it is refused
        var.setter = setter
        self._bind_array({Real: "real", Integer: "integer", Boolean: "boolean"}[kind],
                         var.value_reference, array, index, setter is not None)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Keep the start time: the outputs after initialisation are those at ``start_time``
        and the model's clock starts there (docs/interface.md §5)."""
        self._start_time = float(start_time)

    def exit_initialization_mode(self) -> None:
        # An exception escaping into pythonfmu's wrapper takes its fatal path, which can
        # crash the host process: failures are logged as errors and refuse every step.
        try:
            self._build_model()
            self._setup = self._parameter_setup()
        except Exception as exc:
            self._failure = f"initialisation failed: {exc}"
            self.log(self._failure, Fmi2Status.error)

    def _build_model(self) -> None:
        if code_conflict is not None:  # another FMU's slave or physics of the same names
            conflict = code_conflict(Path(self.resources), [__name__, "vehicle_fmu"])
            if conflict:
                raise RuntimeError(conflict)
        params = VehicleParameters.load(self.vehicle)
        curvature_radius = self.radius if self.radius != 0.0 else math.inf
        # heading azimuth_bridge_start at the bridge start, as the deck: the ground
        # acceleration maps onto the vehicle's frames as onto the bridge's
        alignment = Alignment.circular_through(curvature_radius, self.line_length,
                                               self.azimuth_bridge_start,
                                               self.approach_length, cant=self.cant)
        line = alignment.track(self.track_offset)
        self._s_bridge = float(line.s(self.approach_length))
        s_bridge_end = float(line.s(self.approach_length + self.bridge_length))
        self._bridge_span = (self._s_bridge, s_bridge_end)
        s_front = self.s_front0 - (self.position_in_train - 1) * self.vehicle_spacing
        self._model = VehicleModel(
            params, line, self.speed, s_front + self._s_bridge, contact=self.contact,
            conicity=self.conicity, friction=self.friction, creep_scale=self.creep_scale,
            track_index=self.track)
        car = self._model.layout.body_names.index("car")
        self._car_z = self._model.layout.slot_of(car, "z")
        self._state = self._model.equilibrium_state(self._start_time)
        instant = self._instant_at(self._start_time)
        self._publish(instant, self._model.wheel_forces(self._state),
                      instant.rail_kinematics(self._rail))

    def _publish(self, instant: _Instant, wheel: WheelForces,
                 rail: RailKinematics | None = None) -> None:
        """Write the outputs of the wheels at ``instant`` with their forces ``wheel`` and the
        current state's monitors (the wheelsets' positions relative to ``rail``, the rail
        motion of the step; ``None``: at rest)."""
        self._out[:, 3:] = wheel.force
        self._floor[...] = wheel.floor_acceleration
        self._wheelset[:] = self._model.wheelset_lateral_position(self._state, rail)
        self._publish_instant(instant)

    def _publish_instant(self, instant: _Instant) -> None:
        """Write the outputs of the wheels' positions at ``instant`` and the monitors of the
        current state (the car body's z and z̈, the floor accelerations at the centre from
        the floor buffer)."""
        self._out[:, :3] = instant.outputs
        self._track_out[:] = instant.track
        self._on_bridge[:] = instant.on_bridge
        monitor, z = self._monitor, self._car_z
        monitor[0] = self._state.q[z]
        monitor[1] = self._state.qdd[z]
        monitor[2:] = self._floor[1]

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failure:
            self.log(self._failure, Fmi2Status.error)
            return False
        try:
            self._advance(current_time, step_size)
        except Exception as exc:  # bad input or a failed physics step; state unchanged
            self.log(f"t = {current_time:.6g} s: {exc}", Fmi2Status.error)
            return False
        return True

    def _advance(self, current_time: float, step_size: float) -> None:
        """One step from the input buffers, its outputs written into the output buffers
        (:meth:`VehicleModel.step_into`: the forces, floor accelerations and wheelset
        positions of :meth:`_publish`, bit for bit, without the objects in between)."""
        check_step_start(current_time, self._state.t)
        instant = self._instant_at(current_time + step_size)
        self._state = self._model.step_into(
            self._state, step_size, self._rail, instant.on_bridge, self._ground,
            self._out[:, 3:], self._floor, self._wheelset, warm=self.warm_steps)
        self._publish_instant(instant)

    def _instant_at(self, t: float) -> _Instant:
        """The wheels' contact points at time ``t`` [s] and what follows from them, kept for
        the repeated steps to the same end time of a coupled macro step (the running motion
        is prescribed: they depend on ``t`` only)."""
        instant = self._instant
        if instant is None or instant.t != t:
            # the contact points (model.wheel_points), their outputs and whether they lie
            # on the bridge, both ends included, in one compiled call
            model = self._model
            outputs, on_bridge, count = model.published_wheel_points(t, self._s_bridge,
                                                                     self._bridge_span)
            instant = self._instant = _Instant(t, outputs, on_bridge, count,
                                               model.wheel_tracks)
        return instant
