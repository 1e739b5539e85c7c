"""An FMU seen through the contact interface: interface names, SI units, rollback.

:class:`InterfaceFMU` loads a vehicle or bridge FMU with FMPy, checks it against the
interface (with an optional :class:`~cosim.interface.mapping.InterfaceMapping`), and sets and
gets values by interface name, converting units, so a differently named third-party FMU
connects unchanged. Legal call order::

    fmu = InterfaceFMU(path, "vehicle", "veh1", parameters={...})   # instantiated, initialised
    fmu.set({...}); fmu.do_step(t, h); fmu.get([...])             # repeated
    state = fmu.save_state(); ...; fmu.restore_state(state); fmu.free_state(state)
    fmu.close()

A failed FMI call raises :class:`cosim.errors.SubsystemError` naming the instance, the FMI
function, the time and the messages the FMU logged during the call. Messages are filed by
instance name, so instance names must be unique within a process.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.fmi2 import (
    FMU2Slave,
)

from cosim.errors import SubsystemError
from cosim.interface.checking import Kind, check_fmu
from cosim.interface.mapping import InterfaceMapping, VariableMap
from cosim.master import fmi_logging, pythonfmu_exit
from cosim.master.extraction import extract_fmu

__all__ = ["InterfaceFMU"]

log = logging.getLogger(__name__)
_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_ERROR, _FATAL = 3, 4
_MESSAGES: dict[str, list[tuple[int, str]]] = {}
"""Messages of the current FMI call, by instance name (FMPy's logger proxy is global)."""


def _record(name: str):
    def handler(status: int, text: str) -> None:
        _MESSAGES.setdefault(name, []).append((status, text))
        level = logging.WARNING if status >= 1 else logging.DEBUG
        log.log(level, "%s [%s] %s", name, _STATUS[min(status, 5)], text)

    return handler


_UNSAFE_PATH_CHARS = set("#%")
"""Characters pythonfmu cannot handle in the unzip folder path."""


class InterfaceFMU:
    """One instance of a vehicle or bridge FMU addressed by interface names.

    Parameters
    ----------
    path
        The ``.fmu`` file.
    kind
        ``"vehicle"`` or ``"bridge"`` (the interface it is checked against).
    instance_name
        FMI instance name (used in error messages).
    mapping
        Interface name -> FMU name/unit; identity when ``None``.
    parameters
        Start values of parameters, set before initialisation: by interface name, in SI
        units, for those the mapping names (the parameters a study sets,
        ``docs/interface.md`` §2.1; converted to the FMU's name and unit), else by the FMU's
        own names.
    start_time
        Simulation start time [s].
    unzip_dir
        Where to unzip; a fresh temporary folder (removed by :meth:`close`) when ``None``.

    Raises
    ------
    ConfigurationError
        If the FMU does not conform to the interface (every problem listed).
    SubsystemError
        If an FMI call fails.
    """

    def __init__(
        self,
        path: str | Path,
        kind: Kind,
        instance_name: str,
        mapping: InterfaceMapping | None = None,
        parameters: Mapping[str, Any] | None = None,
        start_time: float = 0.0,
        unzip_dir: str | Path | None = None,
    ) -> None:
        self.name = instance_name
        self.mapping = mapping or InterfaceMapping()
        self.model_description = check_fmu(path, kind, self.mapping)
        self._variables = {v.name: v for v in self.model_description.modelVariables}
        self._own_dir = unzip_dir is None
        if unzip_dir is not None and (_UNSAFE_PATH_CHARS & set(str(unzip_dir))
                                      or not str(unzip_dir).isascii()):
            raise SubsystemError(instance_name, "extract", None, f"unsafe path {unzip_dir}")
        # the master's checked extraction, by default into a folder pythonfmu can load from
        # (no '#', '%' or non-ASCII characters)
        self._unzip_dir = str(extract_fmu(path, None if unzip_dir is None else Path(unzip_dir)))
        self.time = start_time
        self._messages = _MESSAGES.setdefault(instance_name, [])
        self._fatal = self._errored = False
        self._slave: FMU2Slave | None = None
        self._instantiated = self._initialized = False
        try:
            self._start(start_time, parameters or {})
        except BaseException:
            self.close()
            raise

    def _start(self, start_time: float, parameters: Mapping[str, Any]) -> None:
        """Instantiate, set the parameters and initialise."""
        md = self.model_description
        self._slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzip_dir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        callbacks = fmi_logging.shared_callbacks()
        fmi_logging.register(self.name, _record(self.name))
        with pythonfmu_exit.instantiating(self._slave, md.generationTool):
            self._call("fmi2Instantiate", self._slave.instantiate, callbacks=callbacks,
                       loggingOn=True)
        self._instantiated = True
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, startTime=start_time)
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)
        for name, value in parameters.items():
            if name in self.mapping.entries:
                self.set({name: value})  # by interface name, converted as inputs are
            else:
                self._set_raw(name, value)
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)
        self._initialized = True
        errors = [text for status, text in self._messages if status >= _ERROR]
        if errors:  # pythonfmu slaves report initialisation failures by logging them
            raise SubsystemError(self.name, "fmi2ExitInitializationMode", start_time,
                                 "; ".join(errors))

    def _call(self, what: str, func, *args, **kwargs):
        self._messages.clear()
        try:
            result = func(*args, **kwargs)
        except Exception as exc:  # FMPy raises FMICallException; pythonfmu adds others
            status = getattr(exc, "status", None)
            self._fatal = self._fatal or status == _FATAL
            self._errored = self._errored or status == _ERROR
            reason = "; ".join([str(exc), *(text for _, text in self._messages)])
            raise SubsystemError(self.name, what, self.time, reason) from exc
        refused = [text for status, text in self._messages if status >= _ERROR]
        if refused and what.startswith("fmi2Set"):
            # a pythonfmu slave refuses a set by logging it (it cannot return fmi2Error
            # there); the instance goes on as before the call
            raise SubsystemError(self.name, what, self.time, "; ".join(refused))
        return result

    def _set_raw(self, fmu_name: str, value: Any) -> None:
        var = self._variables.get(fmu_name)
        if var is None:
            raise SubsystemError(self.name, "set", self.time, f"no variable {fmu_name!r}")
        vr = [var.valueReference]
        setter = {
            "Real": (self._slave.setReal, float),
            "Integer": (self._slave.setInteger, int),
            "Boolean": (self._slave.setBoolean, bool),
            "String": (self._slave.setString, str),
        }[var.type]
        self._call(f"fmi2Set{var.type}", setter[0], vr, [setter[1](value)])

    def _entry(self, name: str) -> tuple[VariableMap, Any]:
        entry = self.mapping[name]
        var = self._variables.get(entry.fmu_name)
        if var is None:
            raise SubsystemError(self.name, "lookup", self.time, f"no variable {name!r}")
        return entry, var

    def set(self, values: Mapping[str, float | int | bool]) -> None:
        """Set inputs by interface name (SI units; converted to the FMU's units)."""
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            entry, var = self._entry(name)
            if var.type == "Real":
                value = entry.to_fmu(float(value))
            vrs, vals = by_type.setdefault(var.type, ([], []))
            vrs.append(var.valueReference)
            vals.append(value)
        for typ, (vrs, vals) in by_type.items():
            func = {"Real": self._slave.setReal, "Integer": self._slave.setInteger,
                    "Boolean": self._slave.setBoolean}[typ]
            self._call(f"fmi2Set{typ}", func, vrs, vals)

    def get(self, names: Iterable[str]) -> dict[str, float | int | bool]:
        """Get outputs by interface name (converted to SI units)."""
        names = list(names)
        groups: dict[str, list[tuple[str, VariableMap, int]]] = {}
        for name in names:
            entry, var = self._entry(name)
            groups.setdefault(var.type, []).append((name, entry, var.valueReference))
        out: dict[str, float | int | bool] = {}
        for typ, items in groups.items():
            func = {"Real": self._slave.getReal, "Integer": self._slave.getInteger,
                    "Boolean": self._slave.getBoolean}[typ]
            raw = self._call(f"fmi2Get{typ}", func, [vr for _, _, vr in items])
            for (name, entry, _), value in zip(items, raw, strict=True):
                out[name] = entry.to_interface(value) if typ == "Real" else value
        return {name: out[name] for name in names}

    def get_array(self, names: Iterable[str]) -> np.ndarray:
        """Get Real outputs by interface name as a float array (SI units)."""
        return np.array([float(v) for v in self.get(names).values()])

    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h``; inputs set before are end-of-step values."""
        self.time = t
        self._call("fmi2DoStep", self._slave.doStep, currentCommunicationPoint=t,
                   communicationStepSize=h)
        self.time = t + h

    def save_state(self) -> Any:
        """Return a new FMU state (free it with :meth:`free_state`)."""
        return self._call("fmi2GetFMUstate", self._slave.getFMUstate)

    def restore_state(self, state: Any) -> None:
        """Restore a state taken by :meth:`save_state` or :meth:`deserialize_state`."""
        self._call("fmi2SetFMUstate", self._slave.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        """Free a state taken by :meth:`save_state` or :meth:`deserialize_state`."""
        self._call("fmi2FreeFMUstate", self._slave.freeFMUstate, state)

    def serialize_state(self, state: Any) -> bytes:
        """Return the serialised bytes of a state."""
        return bytes(self._call("fmi2SerializeFMUstate", self._slave.serializeFMUstate, state))

    def deserialize_state(self, data: bytes) -> Any:
        """Return a new state from bytes of :meth:`serialize_state` (free it after use)."""
        return self._call("fmi2DeSerializeFMUstate", self._slave.deSerializeFMUstate, data)

    def close(self) -> None:
        """Terminate and free the instance, and remove the unzip folder if it was ours.

        The instance is freed (``fmi2FreeInstance``, which also unloads the library) also
        when ``fmi2Terminate`` fails; that failure is then raised as a
        :class:`SubsystemError`. After an fmi2Error status only ``fmi2FreeInstance`` is
        called, and after an fmi2Fatal status, from any call including ``fmi2Terminate``,
        none: the instance is abandoned (FMI 2.0, section 2.1.3). When
        ``fmi2Instantiate`` failed, the library is unloaded. A second call does nothing.
        """
        try:
            slave, self._slave = self._slave, None
            if self._instantiated:
                self._instantiated = False
                if not self._fatal:
                    try:
                        if self._initialized and not self._errored:
                            self._call("fmi2Terminate", slave.terminate)
                    finally:
                        if not self._fatal:
                            slave.freeInstance()
            elif slave is not None:  # the library loaded, but fmi2Instantiate failed
                slave.freeLibrary()
        finally:
            _MESSAGES.pop(self.name, None)
            fmi_logging.unregister(self.name)
            if self._own_dir:
                shutil.rmtree(self._unzip_dir, ignore_errors=True)
