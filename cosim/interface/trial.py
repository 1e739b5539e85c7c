"""A trial run of a vehicle FMU on rigid, motionless rails: what ``cosim check-fmu`` reports
after the interface check.

:func:`trial_vehicle` initialises one instance on the approach to the bridge (its front end
100 m before the bridge start, rails and ground at rest: every rail input and ground
acceleration 0), takes ``steps`` steps and checks what a co-simulation relies on:

- every output is finite at every step;
- each contact point lies off the bridge (``wheel[k].on_bridge`` false for s < 0) and moves
  at the running speed ``speed`` when the FMU declares it (to 0.1 %);
- every wheel presses on its rail: ``wheel[k].Fz`` < 0 (the interface's z_T points up);
- when the FMU can get and set its state: a restored state reproduces the steps after it
  exactly, outputs bit for bit (the implicit master's rollback depends on it), and so does a
  serialised one when it can serialise.

Units are the interface's (m, s, N), through the mapping for an FMU with names and units of
its own (``docs/interface.md`` §7).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cosim.interface.mapping import InterfaceMapping
from cosim.interface.variables import WHEELS_PER_VEHICLE, vehicle_parameters, wheel_name

if TYPE_CHECKING:
    from fmpy.model_description import ModelDescription

#: Front end of the trial vehicle at t = 0 [m from the bridge start]: on the approach
TRIAL_FRONT_M = -100.0

#: Running speed set when the FMU declares ``speed`` [m/s] (120 km/h)
TRIAL_SPEED_MPS = 120 / 3.6

#: Bridge length set when the FMU declares ``bridge_length`` [m] (the paper bridge)
TRIAL_BRIDGE_M = 207.0

#: Steps after a restored state compared with the first run of them
REPLAYED_STEPS = 5

_OUTPUTS = ("s", "v", "y", "Fx", "Fy", "Fz")
_RAIL_INPUTS = ("uy", "uz", "vy", "vz", "ay", "az")
_GROUND_INPUTS = ("ground.a_east", "ground.a_north", "ground.a_up")


@dataclass
class VehicleTrial:
    """What :func:`trial_vehicle` found.

    Attributes
    ----------
    steps, step_s
        Steps taken and their size [s].
    set_parameters
        The study parameters set (interface names, SI units).
    offsets_m
        Distance of each wheel's contact point behind the front end at the start [m].
    speed_mps
        Mean ds/dt of the contact points over the trial [m/s].
    wheel_loads_n
        −Fz of each wheel at the last step [N] (the load on the rail).
    replay
        ``"bitwise"``, ``"differs"`` or ``"not supported"`` (get/set state), and the same
        for a serialised state.
    problems
        Every departure from what a co-simulation needs; empty when the trial passed.
    """

    steps: int
    step_s: float
    set_parameters: dict[str, float | int]
    offsets_m: np.ndarray = field(default_factory=lambda: np.empty(0))
    speed_mps: float = float("nan")
    wheel_loads_n: np.ndarray = field(default_factory=lambda: np.empty(0))
    replay: str = "not supported"
    serialised_replay: str = "not supported"
    problems: list[str] = field(default_factory=list)


def _output_names() -> list[str]:
    return [wheel_name(k, q) for k in range(1, WHEELS_PER_VEHICLE + 1) for q in _OUTPUTS]


def _step_outputs(fmu, t: float, h: float, names: list[str], on_bridge: list[str]):
    """Hold the rails and ground at rest, step, and read the outputs."""
    fmu.set({**{wheel_name(k, q): 0.0 for k in range(1, WHEELS_PER_VEHICLE + 1)
                for q in _RAIL_INPUTS}, **dict.fromkeys(_GROUND_INPUTS, 0.0)})
    fmu.do_step(t, h)
    flags = fmu.get(on_bridge)
    return fmu.get_array(names), np.array([bool(flags[n]) for n in on_bridge])


def _replayed(fmu, state, n0: int, h: float, names: list[str], on_bridge: list[str],
              first: list[np.ndarray]) -> str:
    """Restore ``state`` (taken before step ``n0``) and step again: "bitwise" when the
    outputs are those of ``first``. Step n starts at n·h, as in the first run."""
    fmu.restore_state(state)
    again = [_step_outputs(fmu, (n0 + j) * h, h, names, on_bridge)[0]
             for j in range(len(first))]
    same = all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    return "bitwise" if same else "differs"


def trial_vehicle(path: str | Path, mapping: InterfaceMapping | None = None,
                  steps: int = 40, step_s: float = 0.005,
                  model_description: ModelDescription | None = None) -> VehicleTrial:
    """Run a vehicle FMU (checked against the contact interface first) on rigid, motionless
    rails for ``steps`` steps of ``step_s`` [s]; see the module docstring.
    ``model_description``: that of :func:`~cosim.interface.check_fmu` when the caller has
    checked the FMU already (with the same mapping).

    Raises
    ------
    ConfigurationError
        The FMU does not conform to the interface (every problem listed).
    cosim.errors.SubsystemError
        An FMI call fails (its message names the call).
    """
    if steps < REPLAYED_STEPS + 2 or not step_s > 0:
        raise ValueError(f"a trial needs at least {REPLAYED_STEPS + 2} steps of positive "
                         f"size, got {steps} of {step_s}")
    from cosim.interface.checking import check_fmu
    from cosim.interface.connected_fmu import InterfaceFMU  # FMPy: here, when needed

    mapping = mapping or InterfaceMapping()
    md = model_description or check_fmu(path, "vehicle", mapping)
    declared = {v.name for v in md.modelVariables if v.causality == "parameter"}
    values = {"speed": TRIAL_SPEED_MPS, "s_front0": TRIAL_FRONT_M, "track": 1,
              "bridge_length": TRIAL_BRIDGE_M}
    parameters = {p.name: values[p.name] for p in vehicle_parameters()
                  if mapping.fmu_name(p.name) in declared}
    trial = VehicleTrial(steps, step_s, parameters)
    names = _output_names()
    on_bridge = [wheel_name(k, "on_bridge") for k in range(1, WHEELS_PER_VEHICLE + 1)]
    can_get_set = bool(md.coSimulation.canGetAndSetFMUstate)
    can_serialise = can_get_set and bool(md.coSimulation.canSerializeFMUstate)
    fmu = InterfaceFMU(path, "vehicle", "trial_vehicle", mapping, parameters=parameters)
    try:
        start = fmu.get_array(names).reshape(WHEELS_PER_VEHICLE, len(_OUTPUTS))
        history, state, kept = [start], None, None
        for n in range(steps):
            if n == steps - REPLAYED_STEPS and can_get_set:  # the state before step n
                state = fmu.save_state()
                kept = fmu.serialize_state(state) if can_serialise else None
            outputs, flags = _step_outputs(fmu, n * step_s, step_s, names, on_bridge)
            history.append(outputs.reshape(WHEELS_PER_VEHICLE, len(_OUTPUTS)))
            if not np.all(np.isfinite(outputs)):
                trial.problems.append(f"outputs are not finite after step {n + 1} "
                                      f"(t = {(n + 1) * step_s:g} s)")
                return trial
            s = history[-1][:, 0]
            if np.any(flags & (s < 0)):
                trial.problems.append(f"wheel[k].on_bridge is true at s < 0 (step {n + 1})")
        tail = [h.ravel() for h in history[-REPLAYED_STEPS:]]
        n0 = steps - REPLAYED_STEPS
        if state is not None:
            trial.replay = _replayed(fmu, state, n0, step_s, names, on_bridge, tail)
            fmu.free_state(state)
            if kept is not None:
                restored = fmu.deserialize_state(kept)
                trial.serialised_replay = _replayed(fmu, restored, n0, step_s, names,
                                                    on_bridge, tail)
                fmu.free_state(restored)
    finally:
        fmu.close()
    _judge(trial, np.stack(history))
    return trial


def _judge(trial: VehicleTrial, history: np.ndarray) -> None:
    """Fill in the measured figures and the problems of a trial that stayed finite.
    ``history``: (steps + 1, wheels, outputs) from the start."""
    s = history[:, :, 0]
    front = trial.set_parameters.get("s_front0")
    trial.offsets_m = (front if front is not None else s[0].max()) - s[0]
    duration = trial.steps * trial.step_s
    trial.speed_mps = float(np.mean(s[-1] - s[0]) / duration)
    trial.wheel_loads_n = -history[-1, :, 5]
    speed = trial.set_parameters.get("speed")
    if speed is not None and abs(trial.speed_mps - speed) > 1e-3 * speed:
        trial.problems.append(f"the contact points move at {trial.speed_mps:.4g} m/s, not at "
                              f"the speed set ({speed:.4g} m/s)")
    unloaded = [k + 1 for k, load in enumerate(trial.wheel_loads_n) if not load > 0]
    if unloaded:
        trial.problems.append(
            "wheel[k].Fz must be negative (the wheel presses on the rail; z_T points up): "
            f"not so for wheels {unloaded}")
    for what, result in (("a restored state", trial.replay),
                         ("a deserialised state", trial.serialised_replay)):
        if result == "differs":
            trial.problems.append(f"{what} does not reproduce the steps after it: the "
                                  "implicit master's rollback needs that")


__all__ = ["REPLAYED_STEPS", "TRIAL_FRONT_M", "VehicleTrial", "trial_vehicle"]
