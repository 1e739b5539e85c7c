"""FMI 2.0 co-simulation slave of the bridge (pythonfmu), delegating to :mod:`bridge_fmu`.

Variables (``docs/interface.md``): per contact slot i = 1..n_contacts the inputs
``contact[i].active/track/s/v/y/Fx/Fy/Fz`` and outputs ``contact[i].uy/uz/vy/vz/ay/az`` with
the optional ``contact[i].vx/yaw`` (interface 1.1);
``ground.a_east/a_north/a_up``; the deck-midpoint monitors ``deck_mid.uz/ur/az/ar``.
Inputs set before ``do_step(t, h)`` are the values at t + h. The slot count is a structural
parameter read from ``cosim_bridge_structure.toml`` in this instance's resources folder.

The input and output buffers are views of one contiguous block (:class:`BufferBlock`), so a
request for variables of one type is one index of one array. FMU state: the bridge state (a
value: a step returns a new one) and a copy of the block; restoring copies it back in place,
so one saved state can be restored any number of times. Serialised with pickle
(:class:`vehicle_fmu.slave_state.SlaveStates`).
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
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
    prefer_installed(["bridge_fmu", "vehicle_fmu"])

from bridge_fmu.damping import RayleighDamping
from bridge_fmu.model import BridgeModel, PreparedStep
from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.array_variables import ArrayVariables
from vehicle_fmu.contact_data import ContactPoints
from vehicle_fmu.slave_state import SlaveStates, check_step_start

DEFAULT_CONTACTS = 80
_REAL_IN = ("s", "v", "y", "Fx", "Fy", "Fz")
_RAIL_OUT = ("uy", "uz", "vy", "vz", "ay", "az", "vx", "yaw")
_MONITORS = ("deck_mid.uz", "deck_mid.ur", "deck_mid.az", "deck_mid.ar")
_PAR = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
_IN = {"causality": Fmi2Causality.input, "variability": Fmi2Variability.continuous}
_IN_DISCRETE = {"causality": Fmi2Causality.input, "variability": Fmi2Variability.discrete}
_OUT = {"causality": Fmi2Causality.output, "variability": Fmi2Variability.continuous}


def _buffer_layout(n: int) -> dict[str, tuple[tuple[str, tuple[int, ...]], ...]]:
    """The slave's buffers, attributes ``_<name>`` (never replaced, updated in place), by
    FMI type, for ``n`` contact slots."""
    # in the order a master asks for them: the inputs, then the outputs, each one slice
    return {"real": (("inputs", (n, len(_REAL_IN))), ("ground", (3,)),
                     ("rail", (n, len(_RAIL_OUT))), ("monitor", (len(_MONITORS),))),
            "integer": (("track", (n,)),),
            "boolean": (("active", (n,)),)}


def slot_count(resources: str | None) -> int:
    """Read ``n_contacts`` from the resources folder (default 80 without the file)."""
    path = Path(resources) / "cosim_bridge_structure.toml" if resources else None
    if path is None or not path.is_file():
        return DEFAULT_CONTACTS
    return int(tomllib.loads(path.read_text())["n_contacts"])


class CosimBridge(SlaveStates, ArrayVariables, Fmi2Slave):
    """Bridge FMU: ``n_contacts`` contact slots over a :class:`~bridge_fmu.model.BridgeModel`
    built in ``exit_initialization_mode`` from the parameters."""

    author = "cosim"
    description = "Curved railway bridge (finite elements) with moving wheel-rail contact slots"

    def __init__(self, **kwargs):
        n = int(kwargs.pop("n_contacts", 0)) or slot_count(kwargs.get("resources"))
        super().__init__(**kwargs)
        self.n_contacts = n
        self.parameter_file, self.integrator = "", "full"
        self.n_modes, self.modal_cutoff, self.ec8_traffic_mass = 0, 0.0, False
        self.damping_ratio, self.damping_f1, self.damping_f2 = 0.02, 1.5, 10.0
        self.azimuth0, self.override_azimuth = 0.0, False
        self._block = self._use_block(_buffer_layout(n))
        self._track[:] = 1
        self._buffers = self._block.memory  # the bytes of every buffer
        self._model: BridgeModel | None = None
        self._state = None
        self._kept_step: tuple | None = None  # (state, inputs key, PreparedStep or None)
        self._start_time = 0.0  # fmi2SetupExperiment's startTime: the clock's origin
        self._failure = ""
        self._register()

    def _register(self) -> None:
        self.register_variable(Integer("n_contacts", causality=Fmi2Causality.local,
                                       variability=Fmi2Variability.constant,
                                       initial=Fmi2Initial.exact, getter=lambda: self.n_contacts))
        for name in ("parameter_file", "integrator"):
            self.register_variable(String(name, **_PAR))
        self.register_variable(Integer("n_modes", **_PAR))
        for name in ("modal_cutoff", "damping_ratio", "damping_f1", "damping_f2", "azimuth0"):
            self.register_variable(Real(name, **_PAR))
        for name in ("ec8_traffic_mass", "override_azimuth"):
            self.register_variable(Boolean(name, **_PAR))
        for i in range(self.n_contacts):
            self._array_var(Boolean, f"contact[{i + 1}].active", self._active, (i,),
                            _IN_DISCRETE)
            self._array_var(Integer, f"contact[{i + 1}].track", self._track, (i,), _IN_DISCRETE)
            for c, q in enumerate(_REAL_IN):
                self._array_var(Real, f"contact[{i + 1}].{q}", self._inputs, (i, c), _IN)
            for c, q in enumerate(_RAIL_OUT):
                self._array_var(Real, f"contact[{i + 1}].{q}", self._rail, (i, c), _OUT)
        for c, q in enumerate(("a_east", "a_north", "a_up")):
            self._array_var(Real, f"ground.{q}", self._ground, (c,), _IN)
        for c, name in enumerate(_MONITORS):
            self._array_var(Real, name, self._monitor, (c,), _OUT)

    def _array_var(self, kind: type, name: str, array: np.ndarray, index: tuple,
                   attrs: dict) -> None:
        """Register a variable read from (and, for non-outputs, written to) array[index]."""
        setter = None if attrs is _OUT else (lambda v: array.__setitem__(index, v))
        var = kind(name, getter=lambda: array[index], setter=setter, **attrs)
        self.register_variable(var)
        self._bind_array({Real: "real", Integer: "integer", Boolean: "boolean"}[kind],
                         var.value_reference, array, index, setter is not None)

    def _parameters(self) -> BridgeParameters:
        params = (BridgeParameters.from_toml(self.parameter_file) if self.parameter_file
                  else BridgeParameters.paper())
        if not self.override_azimuth:
            return params
        return replace(params, azimuth0=float(self.azimuth0))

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
            conflict = code_conflict(Path(self.resources), [__name__, "bridge_fmu", "vehicle_fmu"])
            if conflict:
                raise RuntimeError(conflict)
        damping = RayleighDamping((self.damping_ratio,) * 2, (self.damping_f1, self.damping_f2))
        self._model = BridgeModel(
            self._parameters(), integrator=self.integrator, n_modes=self.n_modes or None,
            cutoff_hz=self.modal_cutoff or None, ec8_traffic_mass=self.ec8_traffic_mass,
            damping=damping)
        self._state = replace(self._model.initial_state(), t=self._start_time)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Keep the start time: the bridge's clock starts there (its first step starts
        at it, :func:`~vehicle_fmu.slave_state.check_step_start`)."""
        self._start_time = float(start_time)

    def _points(self) -> ContactPoints:
        """The contact points of the slots (inactive ones at s = 0 of track 1), built
        without the validating constructor: the fields are the slave's own arrays of the
        right dtypes and shapes (``v``, ``y`` and ``active`` views of the input buffers)."""
        inputs, active = self._inputs, self._active
        return ContactPoints.trusted(np.where(active, self._track, 1),
                                     np.where(active, inputs[:, 0], 0.0), inputs[:, 1],
                                     inputs[:, 2], active)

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
        check_step_start(current_time, self._state.t)
        forces = np.where(self._active[:, None], self._inputs[:, 3:], 0.0)
        # the rail motion packed as the outputs lie, per slot (u, v, a) side by side, then
        # v_x and the yaw (_RAIL_OUT), zero for the inactive slots: one copy
        prepared = self._prepared_step(current_time, step_size)
        if prepared is None:  # not one compiled call (the modal integrator, no active slot)
            self._state, self._rail[...] = self._model.step_packed(
                self._state, step_size, self._points(), forces, self._ground.copy(),
                t_end=current_time + step_size)
        else:
            self._state, _, self._rail[...] = prepared.run(forces)
        self._monitor[:] = self._model.midpoint_motion(self._state)

    def _prepared_step(self, current_time: float, step_size: float) -> PreparedStep | None:
        """The model's step from the current state to ``current_time + step_size`` at the
        slots' points under the ground input, all but the forces formed
        (:meth:`BridgeModel.prepare_step`: its ``run(forces)`` is
        :meth:`BridgeModel.step_packed`, bit for bit; ``None`` where that is not one
        compiled call).

        Kept while the state is the same object and the times and the slots' point and
        ground inputs are bitwise those of the last call: the iterations of a coupled macro
        step, each restored to the state of its start, ask for the same step with new
        forces only, and go no further than this comparison."""
        inputs = self._inputs
        key = (current_time, step_size, inputs[:, :3].tobytes(), self._ground.tobytes(),
               self._track.tobytes(), self._active.tobytes())
        kept = self._kept_step
        if kept is not None and kept[0] is self._state and kept[1] == key:
            return kept[2]
        prepared = self._model.prepare_step(self._state, step_size, self._points(),
                                            self._ground.copy(),
                                            t_end=current_time + step_size)
        self._kept_step = (self._state, key, prepared)
        return prepared
