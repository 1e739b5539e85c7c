"""FMI 3.0 co-simulation FMU as a :class:`~cosim.master.subsystem.Subsystem`, over FMPy.

The contract is that of :class:`~cosim.master.fmu.FmuSubsystem`; what differs is FMI 3.0:

- **Types.** Float64 (and Float32) variables are the master's Real, Int32 and the other
  integer types (Int8 … UInt64, Enumeration) its Integer, Boolean its Boolean (a C ``bool``
  in FMI 3.0, one byte); String variables take start values. Float64 and Int32 go straight
  through the master's coupling buffers; the other types through a native buffer converted
  on every transfer (values must fit an int32). Array variables (``<Dimension>``), Binary
  and Clock variables are not offered.
- **Value references** are unique across types, and every get/set call passes
  ``nValues`` (equal to the number of value references for scalars).
- **Stepping.** ``fmi3DoStep`` returns ``eventHandlingNeeded``, ``terminateSimulation``,
  ``earlyReturn`` and ``lastSuccessfulTime``. The instance is created without event mode
  and without early return, so ``eventHandlingNeeded`` carries no request; a step that asks
  to terminate raises :class:`TerminationRequestedError`, an early return
  :class:`EarlyReturnError`, both naming ``lastSuccessfulTime``.
- **Inputs.** FMI 3.0 has no ``SetRealInputDerivatives``: an FMI 3.0 FMU never interpolates
  inputs (``can_interpolate_inputs`` is False); inputs are end-of-step values.
- **Logging.** The FMI 3.0 log callback has no variadic arguments and is passed per
  instance, so each instance owns its callback (kept alive by the FMPy object) and the
  process-wide proxy of :mod:`cosim.master.fmi_logging` is not involved.

Status handling follows FMI 3.0, section 2.2.3: fmi3Discard raises
:class:`Fmi3StepDiscardedError` (a :class:`~cosim.master.fmu.StepDiscardedError`, so a
retry with a smaller step applies); fmi3Error and fmi3Fatal raise :class:`Fmi3CallError`,
after which the subsystem calls only what the standard still allows.
"""

from __future__ import annotations

import ctypes
import logging
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import fmi3
from fmpy.fmi3 import FMU3Slave

from cosim.errors import SubsystemError
from cosim.master import pythonfmu_exit
from cosim.master.extraction import (
    acquire_unzip_folder,
    inspect_fmu,
    release_unzip_folder,
)
from cosim.master.fmu import FmiCallError, FmuStateHandling, StepDiscardedError
from cosim.master.fmu_messages import RecentMessages
from cosim.master.subsystem import Capabilities, IOBinding, Subsystem
from cosim.master.variables import TYPES, Variable, VariableType

log = logging.getLogger(__name__)

STATUS_NAMES3 = ("fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal")

NATIVE_TYPES: dict[str, tuple[VariableType, type, type]] = {
    "Float64": (VariableType.REAL, ctypes.c_double, np.float64),
    "Float32": (VariableType.REAL, ctypes.c_float, np.float32),
    "Int8": (VariableType.INTEGER, ctypes.c_int8, np.int8),
    "UInt8": (VariableType.INTEGER, ctypes.c_uint8, np.uint8),
    "Int16": (VariableType.INTEGER, ctypes.c_int16, np.int16),
    "UInt16": (VariableType.INTEGER, ctypes.c_uint16, np.uint16),
    "Int32": (VariableType.INTEGER, ctypes.c_int32, np.int32),
    "UInt32": (VariableType.INTEGER, ctypes.c_uint32, np.uint32),
    "Int64": (VariableType.INTEGER, ctypes.c_int64, np.int64),
    "UInt64": (VariableType.INTEGER, ctypes.c_uint64, np.uint64),
    "Enumeration": (VariableType.INTEGER, ctypes.c_int64, np.int64),
    "Boolean": (VariableType.BOOLEAN, ctypes.c_bool, np.bool_),
}
"""FMI 3.0 type → (master type, C type, numpy dtype of the native buffer)."""


_ARRAY_CALL = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                               ctypes.c_void_p, ctypes.c_size_t)
"""fmi3Get/Set<Type>(instance, vrs, nvr, values, nValues) with plain addresses: the hot path
passes integers, which ctypes converts much faster than typed pointers."""
_DO_STEP_CALL = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double,
                                 ctypes.c_double, ctypes.c_bool, ctypes.c_void_p,
                                 ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
"""fmi3DoStep with the four output arguments as plain addresses."""


def _address_call(prototype, function):
    """The library function ``function`` called through ``prototype``."""
    return prototype(ctypes.cast(function, ctypes.c_void_p).value)


def _function_type(fmi_type: str) -> str:
    """FMI function suffix of a type (Enumerations travel as Int64)."""
    return "Int64" if fmi_type == "Enumeration" else fmi_type


class Fmi3CallError(FmiCallError):
    """An FMI 3.0 function returned fmi3Error or fmi3Fatal (``status`` holds it)."""

    def __init__(self, instance: str, call: str, time: float | None, status: int,
                 message: str = "") -> None:
        self.status = status
        name = STATUS_NAMES3[status] if 0 <= status < len(STATUS_NAMES3) else str(status)
        SubsystemError.__init__(self, instance, call, time,
                                f"returned {name}" + (f" ({message})" if message else ""))


class Fmi3StepDiscardedError(Fmi3CallError, StepDiscardedError):
    """fmi3DoStep returned fmi3Discard: the step may be retried with a smaller step size."""


class TerminationRequestedError(SubsystemError):
    """fmi3DoStep returned ``terminateSimulation = true``: the FMU cannot go on."""


class EarlyReturnError(SubsystemError):
    """fmi3DoStep returned early although the master did not allow it."""


def cosimulation_attributes(path: str | Path) -> dict[str, str]:
    """The attributes of the ``<CoSimulation>`` element of an FMU's model description.

    FMPy does not read every FMI 3.0 capability flag (``providesDirectionalDerivatives``),
    so they are taken from the XML here. Empty when the element is missing.
    """
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    element = root.find("CoSimulation")
    return dict(element.attrib) if element is not None else {}


def _parse_start(kind: VariableType, text):
    if text is None:
        return None
    if kind is VariableType.BOOLEAN:
        return str(text).lower() in ("true", "1")
    if kind is VariableType.REAL:
        return float(text)
    return int(text)


def fmi3_variables(model_description) -> tuple[dict[str, Variable], dict[str, Variable],
                                                dict[str, str]]:
    """Scalar variables of an FMI 3.0 model description.

    Returns
    -------
    variables
        Connectable variables (Float, Int, Boolean, Enumeration types) by name.
    string_variables
        String variables by name.
    native_types
        FMI 3.0 type name of every variable in ``variables`` and ``string_variables``.
    """
    variables, strings, native = {}, {}, {}
    for sv in model_description.modelVariables:
        if sv.dimensions:
            continue
        if sv.type == "String":
            strings[sv.name] = Variable(sv.name, int(sv.valueReference), VariableType.STRING,
                                        sv.causality, sv.variability or "fixed", "", sv.start)
            native[sv.name] = "String"
            continue
        if sv.type not in NATIVE_TYPES:
            continue
        kind = NATIVE_TYPES[sv.type][0]
        default = "continuous" if kind is VariableType.REAL else "discrete"
        variables[sv.name] = Variable(sv.name, int(sv.valueReference), kind, sv.causality,
                                      sv.variability or default, sv.unit or "",
                                      _parse_start(kind, sv.start))
        native[sv.name] = sv.type
    return variables, strings, native


class _Transfer3:
    """A cached FMI 3.0 get or set call for the variables of one native type.

    ``view`` is the master's buffer view for the master type and ``index`` the positions of
    this call's variables in it; when the native dtype is the view's and the call covers the
    whole view, the view itself is the buffer (``index`` is None) and nothing is copied.
    """

    __slots__ = ("address", "call", "count", "fast", "index", "native", "view", "vrs",
                 "vrs_address")

    def __init__(self, call: str, function, vrs: list[int], view: np.ndarray,
                 positions: list[int], fmi_type: str) -> None:
        dtype = NATIVE_TYPES[fmi_type][2]
        self.call = call
        self.fast = _address_call(_ARRAY_CALL, function)
        self.count = len(vrs)
        self.vrs = (ctypes.c_uint * max(self.count, 1))(*vrs)
        self.view = view
        if np.dtype(dtype) == view.dtype and len(positions) == len(view):
            if not view.flags.c_contiguous:
                raise ValueError("coupling buffer views must be contiguous")
            self.index = None
            self.native = view
        else:
            self.index = np.asarray(positions, dtype=np.intp)
            self.native = np.zeros(self.count, dtype=dtype)
        self.address = self.native.ctypes.data
        self.vrs_address = ctypes.addressof(self.vrs)


class Fmu3Subsystem(FmuStateHandling, Subsystem):
    """One instance of an FMI 3.0 co-simulation FMU.

    Parameters
    ----------
    path
        The ``.fmu`` file (``fmiVersion="3.0"``); checked with
        :func:`~cosim.master.extraction.inspect_fmu` (FMI 3.0 only) and extracted to a safe
        temporary folder, shared by the instances of one file as for
        :class:`~cosim.master.fmu.FmuSubsystem` (removed by the last one's :meth:`terminate`).
    name
        Instance name.
    tolerate_warnings
        Log fmi3Warning and go on, instead of raising :class:`Fmi3CallError`.
    """

    output_call = "fmi3GetFloat64"

    STATE_CALLS = ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState")

    def __init__(self, path: str | Path, name: str, tolerate_warnings: bool = False) -> None:
        super().__init__()
        archive = inspect_fmu(path, versions=("3.0",))
        self.tolerate_warnings = tolerate_warnings
        self.path = Path(path)
        self.name = name
        self.model_description = archive.model_description
        self.variables, self.string_variables, self._native = fmi3_variables(
            self.model_description)
        flags = cosimulation_attributes(path)
        self.capabilities = Capabilities(
            can_get_and_set_state=flags.get("canGetAndSetFMUState") in ("true", "1"),
            can_interpolate_inputs=False,
            provides_directional_derivatives=(
                flags.get("providesDirectionalDerivatives") in ("true", "1")),
        )
        self._once_per_process = (flags.get("canBeInstantiatedOnlyOncePerProcess")
                                  in ("true", "1"))
        self._unzip: Path | None = None
        self._fmu: FMU3Slave | None = None
        self._c = None
        self._time: float | None = None
        self._states: dict[int, ctypes.c_void_p] = {}
        self._next_state = 0
        self._messages = RecentMessages()
        self._failed_status = fmi3.fmi3OK
        self._sets: list[_Transfer3] = []
        self._gets: list[_Transfer3] = []
        self._event = ctypes.c_bool(False)
        self._terminate_flag = ctypes.c_bool(False)
        self._early = ctypes.c_bool(False)
        self._last_time = ctypes.c_double(0.0)
        self._flag_addresses = tuple(ctypes.addressof(v) for v in (
            self._event, self._terminate_flag, self._early, self._last_time))

    # ----------------------------------------------------------------- FMI plumbing
    def _check(self, call: str, status: int) -> None:
        if status == fmi3.fmi3OK:
            return
        if status == fmi3.fmi3Warning and self.tolerate_warnings:
            log.warning("%s: %s returned fmi3Warning at t = %s", self.name, call, self._time)
            return
        if status >= fmi3.fmi3Error:
            self._failed_status = max(self._failed_status, status)
        kind = Fmi3StepDiscardedError if status == fmi3.fmi3Discard else Fmi3CallError
        raise kind(self.name, call, self._time, status, self._messages.reason(status))

    def _on_message(self, _env, status: int, _category, message) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        self._messages.add(status, text)
        level = (logging.INFO if status <= fmi3.fmi3Warning
                 else logging.WARNING if status == fmi3.fmi3Discard else logging.ERROR)
        log.log(level, "%s [%s]: %s", self.name, STATUS_NAMES3[min(int(status), 4)], text)

    def _function(self, name: str):
        return getattr(self._fmu.dll, name)

    def _refuse_if_failed(self, call: str) -> None:
        """Raise instead of calling ``call`` on an instance that returned fmi3Error/Fatal, or
        that is not set up or was terminated."""
        if self._c is None:
            raise SubsystemError(self.name, call, self._time,
                                 "not called: the instance is not set up or was terminated")
        if self._failed_status >= fmi3.fmi3Error:
            status = STATUS_NAMES3[min(self._failed_status, 4)]
            raise SubsystemError(self.name, call, self._time,
                                 f"not called: the FMU returned {status} before")

    @property
    def failed(self) -> bool:
        """True once the FMU returned fmi3Error or fmi3Fatal (no further FMI call is made)."""
        return self._failed_status >= fmi3.fmi3Error

    def _by_name(self, names) -> list[int]:
        return [self.variables[n].value_reference for n in names]

    def _transfers(self, binding: IOBinding, prefix: str) -> list[_Transfer3]:
        """One cached call per native type of the bound variables, in master type order."""
        out = []
        for t in TYPES:
            names = binding.names[t]
            groups: dict[str, list[int]] = {}
            for position, name in enumerate(names):
                groups.setdefault(self._native[name], []).append(position)
            for fmi_type, positions in groups.items():
                call = prefix + _function_type(fmi_type)
                out.append(_Transfer3(call, self._function(call),
                                      self._by_name([names[p] for p in positions]),
                                      binding.values[t], positions, fmi_type))
        return out

    # ----------------------------------------------------------------- interface
    def setup(self, start_time: float, stop_time: float | None,
              start_values: Mapping[str, float | int | bool | str]) -> None:
        md = self.model_description
        self._time = start_time
        self._unzip = acquire_unzip_folder(self.path, shared=not self._once_per_process)
        try:
            self._fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(self._unzip),
                                  modelIdentifier=md.coSimulation.modelIdentifier,
                                  instanceName=self.name)
            # logging on: the FMU's messages explain its failures in the errors raised here
            with pythonfmu_exit.instantiating(self._fmu, md.generationTool):
                self._fmu.instantiate(loggingOn=True, logMessage=self._on_message)
        except Exception as exc:  # FMPy raises plain exceptions (missing symbol, NULL)
            why = self._messages.reason(fmi3.fmi3Error)
            raise SubsystemError(self.name, "fmi3InstantiateCoSimulation", start_time,
                                 "; ".join(filter(None, (str(exc), why)))) from exc
        self._c = self._fmu.component
        self._apply_start_values(start_values)
        self._check("fmi3EnterInitializationMode",
                    self._function("fmi3EnterInitializationMode")(
                        self._c, False, 0.0, start_time, stop_time is not None,
                        stop_time if stop_time is not None else 0.0))
        self._sets = self._transfers(self.inputs, "fmi3Set")
        self._gets = self._transfers(self.outputs, "fmi3Get")
        self._fast_do_step = _address_call(_DO_STEP_CALL, self._function("fmi3DoStep"))
        self.advance = self._make_advance()

    def _make_advance(self):
        """Build the hot-path closure: set inputs, step, get outputs, with cached arguments."""
        c, check, do_step, flags = self._c, self._check, self._fast_do_step, self._flag_addresses
        no_set_prior = not self.rollback
        terminate_flag, early_flag = self._terminate_flag, self._early
        sets = [(tr.fast, tr.vrs_address, tr.count, tr.address, tr.call, tr.index, tr.native,
                 tr.view) for tr in self._sets]
        gets = [(tr.fast, tr.vrs_address, tr.count, tr.address, tr.call, tr.index, tr.native,
                 tr.view) for tr in self._gets]

        def advance(t: float, h: float) -> None:
            if self._failed_status >= fmi3.fmi3Error:
                self._refuse_if_failed("fmi3DoStep")
            for function, vrs, count, address, call, index, native, view in sets:
                if index is not None:
                    native[:] = view[index]
                status = function(c, vrs, count, address, count)
                if status:
                    self._time = t
                    check(call, status)
            status = do_step(c, t, h, no_set_prior, *flags)
            if status:
                self._time = t
                check("fmi3DoStep", status)
            if terminate_flag.value or early_flag.value:
                self._time = t
                self._step_request(t)
            self._time = t + h
            for function, vrs, count, address, call, index, native, view in gets:
                status = function(c, vrs, count, address, count)
                if status:
                    check(call, status)
                if index is not None:
                    view[index] = native

        return advance

    def _apply_start_values(self, start_values: Mapping[str, float | int | bool | str]
                            ) -> None:
        groups: dict[str, list[tuple[int, object]]] = {}
        for key, value in start_values.items():
            variable = self.variables.get(key) or self.string_variables.get(key)
            if variable is not None:
                groups.setdefault(self._native[key], []).append(
                    (variable.value_reference, value))
        for fmi_type, items in groups.items():
            vrs = (ctypes.c_uint * len(items))(*[vr for vr, _ in items])
            if fmi_type == "String":
                values = (ctypes.c_char_p * len(items))(
                    *[str(v).encode("utf-8") for _, v in items])
            else:
                kind, ctype, _ = NATIVE_TYPES[fmi_type]
                convert = float if kind is VariableType.REAL else (
                    bool if kind is VariableType.BOOLEAN else int)
                values = (ctype * len(items))(*[convert(v) for _, v in items])
            call = "fmi3Set" + _function_type(fmi_type)
            self._check(call, self._function(call)(self._c, vrs, len(items), values,
                                                   len(items)))

    def initialize(self) -> None:
        self._check("fmi3ExitInitializationMode",
                    self._function("fmi3ExitInitializationMode")(self._c))

    def set_inputs(self) -> None:
        self._refuse_if_failed("fmi3SetFloat64")
        c = self._c
        for tr in self._sets:
            if tr.index is not None:
                tr.native[:] = tr.view[tr.index]
            status = tr.fast(c, tr.vrs_address, tr.count, tr.address, tr.count)
            if status:
                self._check(tr.call, status)

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        if len(self.inputs.names[VariableType.REAL]):
            raise SubsystemError(self.name, "set_input_slopes", self._time,
                                 "FMI 3.0 FMUs cannot interpolate inputs")

    def expect_rollback(self, rollback: bool) -> None:
        super().expect_rollback(rollback)
        if self._c is not None:
            self.advance = self._make_advance()

    def do_step(self, t: float, h: float) -> None:
        self._refuse_if_failed("fmi3DoStep")
        self._time = t
        status = self._fast_do_step(self._c, t, h, not self.rollback, *self._flag_addresses)
        if status:
            self._check("fmi3DoStep", status)
        self._step_request(t)
        self._time = t + h

    def _step_request(self, t: float) -> None:
        """Raise if the last fmi3DoStep from ``t`` asked to terminate or returned early."""
        if self._terminate_flag.value:
            raise TerminationRequestedError(
                self.name, "fmi3DoStep", t,
                f"the FMU requested to terminate the simulation (terminateSimulation = true, "
                f"lastSuccessfulTime = {self._last_time.value:.6g} s)"
                + (f" ({self._messages.last})" if self._messages.last else ""))
        if self._early.value:
            raise EarlyReturnError(
                self.name, "fmi3DoStep", t,
                f"the FMU returned early at lastSuccessfulTime = {self._last_time.value:.6g} s "
                "although early return was not allowed")

    def get_outputs(self) -> None:
        self._refuse_if_failed("fmi3GetFloat64")
        c = self._c
        for tr in self._gets:
            status = tr.fast(c, tr.vrs_address, tr.count, tr.address, tr.count)
            if status:
                self._check(tr.call, status)
            if tr.index is not None:
                tr.view[tr.index] = tr.native

    def output_input_jacobian(self) -> np.ndarray:
        outs = self._by_name(self.outputs.names[VariableType.REAL])
        ins = self._by_name(self.inputs.names[VariableType.REAL])
        n_out, n_in = len(outs), len(ins)
        jac = np.zeros((n_out, n_in))
        if not (n_out and n_in):
            return jac
        self._refuse_if_failed("fmi3GetDirectionalDerivative")
        unknowns = (ctypes.c_uint * n_out)(*outs)
        knowns = (ctypes.c_uint * n_in)(*ins)
        seed = (ctypes.c_double * n_in)()
        column = (ctypes.c_double * n_out)()
        function = self._function("fmi3GetDirectionalDerivative")
        for j in range(n_in):
            seed[j] = 1.0
            self._check("fmi3GetDirectionalDerivative",
                        function(self._c, unknowns, n_out, knowns, n_in, seed, n_in, column,
                                 n_out))
            seed[j] = 0.0
            jac[:, j] = column[:]
        return jac

    def terminate(self) -> None:
        if self._fmu is not None and self._c is not None:
            self._release_all_states()
            try:
                # FMI 3.0: after fmi3Error only fmi3FreeInstance (or fmi3Reset) is allowed,
                # after fmi3Fatal nothing at all
                if self._failed_status < fmi3.fmi3Error:
                    self._function("fmi3Terminate")(self._c)
                if self._failed_status < fmi3.fmi3Fatal:
                    self._fmu.freeInstance()
            except Exception:  # free what can be freed
                log.warning("%s: terminating after an error", self.name, exc_info=True)
            self._c = None
        elif self._fmu is not None:  # the library loaded but fmi3InstantiateCoSimulation failed
            self._fmu.freeLibrary()
        self.__dict__.pop("advance", None)  # the closure holds addresses in the library
        self._fmu = None
        if self._unzip is not None:
            release_unzip_folder(self._unzip)
            self._unzip = None
