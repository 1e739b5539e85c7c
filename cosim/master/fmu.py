"""FMI 2.0 co-simulation FMU as a :class:`~cosim.master.subsystem.Subsystem`, over FMPy.

FMPy loads the shared library and types the FMI functions; the hot loop calls those typed
functions directly with value-reference arrays and buffers built once in :meth:`setup` (the
buffers are the master's own coupling arrays, so no data is copied). Every status other than
fmi2OK (fmi2Warning too, unless ``tolerate_warnings``) raises :class:`FmiCallError` naming the
instance, the FMI function and the simulation time; fmi2Discard raises the subclass
:class:`StepDiscardedError`, so a caller can retry with a smaller step.

After fmi2Error the instance accepts no call but ``fmi2FreeInstance`` and after fmi2Fatal none
at all (FMI 2.0, section 2.1.3): the subsystem then refuses every further request without
calling the FMU, drops its saved states unfreed, and :meth:`FmuSubsystem.terminate` calls
only what the standard still allows.
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import fmi2
from fmpy.fmi2 import FMU2Slave

from cosim.errors import SubsystemError
from cosim.master import fmi_logging, pythonfmu_exit
from cosim.master.aliases import Conversion, VariableAlias, aliased_variables
from cosim.master.extraction import (
    acquire_unzip_folder,
    inspect_fmu,
    release_unzip_folder,
)
from cosim.master.fmu_messages import RecentMessages
from cosim.master.held_inputs import HeldInputs
from cosim.master.rejection import StepRejectedError
from cosim.master.subsystem import Capabilities, IOBinding, Subsystem
from cosim.master.units import declared_unit, unit_definitions
from cosim.master.variables import TYPES, Variable, VariableType

log = logging.getLogger(__name__)

STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")


class FmiCallError(SubsystemError):
    """An FMI function returned fmi2Error, fmi2Fatal or fmi2Pending (``status`` holds it)."""

    def __init__(self, instance: str, call: str, time: float | None, status: int,
                 message: str = "") -> None:
        self.status = status
        name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        super().__init__(instance, call, time, f"returned {name}" + (f" ({message})"
                                                                       if message else ""))


class StepDiscardedError(FmiCallError, StepRejectedError):
    """fmi2DoStep returned fmi2Discard: the step may be retried with a smaller step size."""


_C_TYPES = {VariableType.REAL: ctypes.c_double, VariableType.INTEGER: ctypes.c_int,
            VariableType.BOOLEAN: ctypes.c_int}
_SET = {VariableType.REAL: "fmi2SetReal", VariableType.INTEGER: "fmi2SetInteger",
        VariableType.BOOLEAN: "fmi2SetBoolean"}
_GET = {VariableType.REAL: "fmi2GetReal", VariableType.INTEGER: "fmi2GetInteger",
        VariableType.BOOLEAN: "fmi2GetBoolean"}


def variables_from_model_description(model_description, strings: bool = False
                                     ) -> dict[str, Variable]:
    """Return the Real, Integer and Boolean scalar variables of an FMPy model description,
    or with ``strings=True`` its String variables."""
    out = {}
    for sv in model_description.modelVariables:
        if strings:
            if sv.type == "String":
                out[sv.name] = Variable(sv.name, int(sv.valueReference), VariableType.STRING,
                                        sv.causality, sv.variability or "fixed", "", sv.start)
            continue
        if sv.type not in ("Real", "Integer", "Boolean", "Enumeration"):
            continue
        kind = VariableType.INTEGER if sv.type == "Enumeration" else VariableType(sv.type)
        start = sv.start
        if start is not None:
            if kind is VariableType.REAL:
                start = float(start)
            elif kind is VariableType.BOOLEAN:
                start = str(start).lower() in ("true", "1")
            else:
                start = int(start)
        out[sv.name] = Variable(sv.name, int(sv.valueReference), kind, sv.causality,
                                sv.variability or "continuous", declared_unit(sv) or "", start)
    return out


class _Transfer:
    """A cached FMI get/set call for one type: function, value references, buffer (and its
    pointer)."""

    __slots__ = ("count", "function", "pointer", "values", "vrs")

    def __init__(self, function, vrs: list[int], values: np.ndarray, ctype) -> None:
        self.count = len(vrs)
        self.function = function
        self.vrs = (ctypes.c_uint * max(self.count, 1))(*vrs)
        if self.count and not values.flags.c_contiguous:
            raise ValueError("coupling buffer views must be contiguous")
        self.values = values
        self.pointer = values.ctypes.data_as(ctypes.POINTER(ctype))


class FmuStateHandling:
    """Save, restore and release FMU states by index, for FMI 2 and FMI 3 subsystems.

    The host class provides ``_c`` (the instance), ``_function(name)``, ``_check(call,
    status)``, ``_refuse_if_failed(call)``, ``_failed_status``, ``_states`` (index → state
    pointer) and ``_next_state``; ``STATE_CALLS`` names its get, set and free functions.
    After an error status the standard allows no further free: a state is then dropped.
    ``_refuse_if_failed`` is called only when the instance is missing (``_c`` is None: not
    set up, or terminated) or has failed, and raises a :class:`SubsystemError` in both
    cases; ``_check`` is called only for a status other than OK (0): on the hot path a save,
    restore or release is the FMI call alone.
    """

    STATE_CALLS: tuple[str, str, str] = ("fmi2GetFMUstate", "fmi2SetFMUstate",
                                         "fmi2FreeFMUstate")
    _ERROR_STATUS = 3  # fmi2Error and fmi3Error

    def save_state(self) -> int:
        call = self.STATE_CALLS[0]
        if self._c is None or self._failed_status >= self._ERROR_STATUS:
            self._refuse_if_failed(call)
        state = ctypes.c_void_p()
        status = self._function(call)(self._c, ctypes.byref(state))
        if status:
            self._check(call, status)
        index = self._next_state
        self._next_state += 1
        self._states[index] = state
        return index

    def restore_state(self, index: int) -> None:
        call = self.STATE_CALLS[1]
        if self._c is None or self._failed_status >= self._ERROR_STATUS:
            self._refuse_if_failed(call)
        status = self._function(call)(self._c, self._states[index])
        if status:
            self._check(call, status)

    def release_state(self, index: int) -> None:
        state = self._states.pop(index)
        if self._failed_status >= self._ERROR_STATUS:  # freeing is not allowed any more
            return
        call = self.STATE_CALLS[2]
        status = self._function(call)(self._c, ctypes.byref(state))
        if status:
            self._check(call, status)

    def _release_all_states(self) -> None:
        """Release every saved state before the instance is freed (logging, not raising, a
        failure: the instance is going away)."""
        for index in list(self._states):
            try:
                self.release_state(index)
            except SubsystemError:
                log.warning("%s: could not free FMU state %d", self.name, index)


class FmuSubsystem(FmuStateHandling, Subsystem):
    """One instance of an FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    path
        The ``.fmu`` file; checked with :func:`~cosim.master.extraction.inspect_fmu` and
        extracted to a safe temporary folder, which the instances of one file in a process
        share unless its model description says ``canBeInstantiatedOnlyOncePerProcess``
        (:func:`~cosim.master.extraction.acquire_unzip_folder`; removed by the last
        instance's :meth:`terminate`).
    name
        Instance name.
    tolerate_warnings
        Log fmi2Warning and go on, instead of raising :class:`FmiCallError` (the default:
        every status other than fmi2OK stops the run).
    """

    output_call = "fmi2GetReal"

    def __init__(self, path: str | Path, name: str, tolerate_warnings: bool = False) -> None:
        super().__init__()
        self.tolerate_warnings = tolerate_warnings
        archive = inspect_fmu(path)
        self.path = Path(path)
        self.name = name
        self.model_description = archive.model_description
        self.variables = variables_from_model_description(self.model_description)
        self.string_variables = variables_from_model_description(self.model_description,
                                                                 strings=True)
        self.unit_definitions = unit_definitions(self.model_description)
        cs = self.model_description.coSimulation
        self.capabilities = Capabilities(
            can_get_and_set_state=bool(cs.canGetAndSetFMUstate),
            can_interpolate_inputs=bool(cs.canInterpolateInputs),
            provides_directional_derivatives=bool(cs.providesDirectionalDerivative),
        )
        self._once_per_process = bool(cs.canBeInstantiatedOnlyOncePerProcess)
        self._unzip: Path | None = None
        self._fmu: FMU2Slave | None = None
        self._c = None
        self._time: float | None = None
        self._states: dict[int, ctypes.c_void_p] = {}
        self._next_state = 0
        self._messages = RecentMessages()
        self._failed_status = fmi2.fmi2OK
        self._set: list[_Transfer] = []
        self._get: list[_Transfer] = []
        self._real_set: list[tuple[_Transfer, str]] = []  # the Real inputs' set call
        self._discrete_set: list[tuple[_Transfer, str]] = []  # Integer and Boolean inputs
        self._held = HeldInputs(0)
        self._aliases: dict[str, VariableAlias] = {}
        self._in_conversion: Conversion | None = None
        self._out_conversion: Conversion | None = None

    def present_as(self, aliases: Mapping[str, VariableAlias]) -> None:
        """Show the master FMU variables under other names and units
        (:mod:`cosim.master.aliases`): ``variables`` is keyed by the aliases, and every Real
        value an alias converts is converted on its way in or out. Call before the
        subsystem joins a system (before :meth:`bind`).

        Raises
        ------
        ValueError
            Called after :meth:`bind`, or an alias that does not fit the FMU (listing each).
        """
        if self._in_conversion is not None:
            raise ValueError(f"{self.name}: aliases must be given before the subsystem is bound")
        fmu_variables = variables_from_model_description(self.model_description)
        try:
            self.variables = aliased_variables(fmu_variables, aliases)
        except ValueError as exc:
            raise ValueError(f"{self.name} ({self.path}): {exc}") from None
        self._aliases = dict(aliases)

    # ----------------------------------------------------------------- FMI plumbing
    def _check(self, call: str, status: int) -> None:
        if status == fmi2.fmi2OK:
            return
        if status == fmi2.fmi2Warning and self.tolerate_warnings:
            log.warning("%s: %s returned fmi2Warning at t = %s", self.name, call, self._time)
            return
        if status >= fmi2.fmi2Error:
            self._failed_status = max(self._failed_status, status)
        kind = StepDiscardedError if status == fmi2.fmi2Discard else FmiCallError
        raise kind(self.name, call, self._time, status, self._messages.reason(status))

    def _on_message(self, status: int, text: str) -> None:
        self._messages.add(status, text)
        level = (logging.INFO if status <= fmi2.fmi2Warning
                 else logging.WARNING if status == fmi2.fmi2Discard else logging.ERROR)
        log.log(level, "%s [%s]: %s", self.name, STATUS_NAMES[min(status, 5)], text)

    def _function(self, name: str):
        return getattr(self._fmu.dll, name)

    def _refuse_if_failed(self, call: str) -> None:
        """Raise instead of calling ``call`` on an instance that returned fmi2Error/Fatal, or
        that is not set up or was terminated."""
        if self._c is None:
            raise SubsystemError(self.name, call, self._time,
                                 "not called: the instance is not set up or was terminated")
        if self._failed_status >= fmi2.fmi2Error:
            status = STATUS_NAMES[min(self._failed_status, 5)]
            raise SubsystemError(self.name, call, self._time,
                                 f"not called: the FMU returned {status} before")

    @property
    def failed(self) -> bool:
        """True once the FMU returned fmi2Error or fmi2Fatal (no further FMI call is made)."""
        return self._failed_status >= fmi2.fmi2Error

    def _by_name(self, names) -> list[int]:
        return [self.variables[n].value_reference for n in names]

    # ----------------------------------------------------------------- interface
    def bind(self, inputs: IOBinding, outputs: IOBinding) -> None:
        real = VariableType.REAL
        self._in_conversion = Conversion(inputs.names[real], self._aliases, inputs.values[real])
        self._out_conversion = Conversion(outputs.names[real], self._aliases,
                                          outputs.values[real])
        # with conversions the FMI calls move the values through buffers of their own
        inputs = IOBinding(inputs.names, {**inputs.values, real: self._in_conversion.fmu})
        outputs = IOBinding(outputs.names, {**outputs.values, real: self._out_conversion.fmu})
        super().bind(inputs, outputs)
        self._slope_names = list(inputs.names[real])

    def setup(self, start_time: float, stop_time: float | None,
              start_values: Mapping[str, float | int | bool]) -> None:
        md = self.model_description
        self._unzip = acquire_unzip_folder(self.path, shared=not self._once_per_process)
        self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(self._unzip),
                              modelIdentifier=md.coSimulation.modelIdentifier,
                              instanceName=self.name)
        callbacks = fmi_logging.shared_callbacks()
        fmi_logging.register(self.name, self._on_message)
        self._callbacks = callbacks
        self._time = start_time
        try:
            # logging on: pythonfmu slaves pass on no message otherwise, not even the
            # exception that failed their step
            with pythonfmu_exit.instantiating(self._fmu, md.generationTool):
                self._fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as exc:
            why = self._messages.reason(fmi2.fmi2Error)
            raise SubsystemError(self.name, "fmi2Instantiate", start_time,
                                 "; ".join(filter(None, (str(exc), why)))) from exc
        self._c = self._fmu.component
        self._check("fmi2SetupExperiment", self._function("fmi2SetupExperiment")(
            self._c, fmi2.fmi2False, 0.0, start_time,
            fmi2.fmi2True if stop_time is not None else fmi2.fmi2False,
            stop_time if stop_time is not None else 0.0))
        self._apply_start_values(start_values)
        self._check("fmi2EnterInitializationMode",
                    self._function("fmi2EnterInitializationMode")(self._c))
        self._set = [_Transfer(self._function(_SET[t]), self._by_name(self.inputs.names[t]),
                               self.inputs.values[t], _C_TYPES[t]) for t in TYPES]
        self._get = [_Transfer(self._function(_GET[t]), self._by_name(self.outputs.names[t]),
                               self.outputs.values[t], _C_TYPES[t]) for t in TYPES]
        active = [(tr, _SET[t], t) for tr, t in zip(self._set, TYPES, strict=True) if tr.count]
        self._real_set = [(tr, call) for tr, call, t in active if t is VariableType.REAL]
        # the discrete inputs are set only when they differ from what the instance holds
        self._discrete_set = [(tr, call) for tr, call, t in active if t is not VariableType.REAL]
        self._held = HeldInputs(len(self._discrete_set))
        self._get_active = [(tr, _GET[t]) for tr, t in zip(self._get, TYPES, strict=True)
                            if tr.count]
        self.advance = self._converting(self._make_advance())
        n = len(self._slope_names)
        self._slope_vrs = (ctypes.c_uint * max(n, 1))(*self._by_name(self._slope_names))
        self._slope_order = (ctypes.c_int * max(n, 1))(*([1] * n))
        self._slope_values = np.zeros(n)
        self._slope_pointer = self._slope_values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._set_slopes = (self._function("fmi2SetRealInputDerivatives")
                            if self.capabilities.can_interpolate_inputs else None)
        self._do_step = self._function("fmi2DoStep")

    def _make_advance(self):
        """Build the hot-path closure: set inputs, step, get outputs, with cached arguments.

        The get and set functions are fresh ctypes function objects of the same library
        symbols without declared argument types, called with arguments that are ctypes
        objects already (instance pointer, value-reference array, ``size_t`` count, buffer
        pointer), so no argument is converted per call; the C functions and what they
        receive are those of FMPy's typed functions. The Real inputs are set at every step;
        the Integer and Boolean ones only when they differ from what the instance holds
        (:class:`~cosim.master.held_inputs.HeldInputs`).
        """
        c, do_step, check = self._c, self._function("fmi2DoStep"), self._check
        no_set_prior = fmi2.fmi2False if self.rollback else fmi2.fmi2True
        sets = [self._unconverted_call(tr, call) for tr, call in self._real_set]
        discrete_sets = [(*self._unconverted_call(tr, call), tr.values, k)
                         for k, (tr, call) in enumerate(self._discrete_set)]
        gets = [self._unconverted_call(tr, call) for tr, call in self._get_active]
        held = self._held

        if len(sets) == 1 and len(gets) == 1 and not discrete_sets:
            (f_set, a_set, c_set), (f_get, a_get, c_get) = sets[0], gets[0]

            def advance_one(t: float, h: float) -> None:
                status = f_set(*a_set)
                if status:
                    self._time = t
                    check(c_set, status)
                status = do_step(c, t, h, no_set_prior)
                if status:
                    self._time = t
                    check("fmi2DoStep", status)
                self._time = t + h
                status = f_get(*a_get)
                if status:
                    check(c_get, status)

            return advance_one

        def advance(t: float, h: float) -> None:
            for function, arguments, call in sets:
                status = function(*arguments)
                if status:
                    self._time = t
                    check(call, status)
            for function, arguments, call, values, k in discrete_sets:
                if held.unchanged(k, values):
                    continue
                held.sending(k)
                status = function(*arguments)
                if status:
                    self._time = t
                    check(call, status)
                held.sent(k, values)
            status = do_step(c, t, h, no_set_prior)
            if status:
                self._time = t
                check("fmi2DoStep", status)
            self._time = t + h
            for function, arguments, call in gets:
                status = function(*arguments)
                if status:
                    check(call, status)

        return advance

    def _converting(self, advance):
        """``advance`` with the aliases' conversions around it, where any value
        converts."""
        into, out = self._in_conversion, self._out_conversion
        if not (into.active or out.active):
            return advance

        def converting_advance(t: float, h: float) -> None:
            into.to_fmu()
            advance(t, h)
            out.to_master()

        return converting_advance

    def _unconverted_call(self, transfer: _Transfer, call: str) -> tuple:
        """``(function, arguments, call)`` of a get/set transfer for :meth:`_make_advance`:
        the symbol ``call`` without argument types (``CDLL[name]`` gives a new function
        object; its result is a C int, the FMI status) and its ctypes arguments."""
        function = self._fmu.dll[call]
        function.restype = ctypes.c_int
        arguments = (ctypes.c_void_p(self._c), transfer.vrs, ctypes.c_size_t(transfer.count),
                     transfer.pointer)
        return function, arguments, call

    def _apply_start_values(self, start_values: Mapping[str, float | int | bool | str]
                            ) -> None:
        texts = [(self.string_variables[k].value_reference, v) for k, v in start_values.items()
                 if k in self.string_variables]
        if texts:
            vrs = (ctypes.c_uint * len(texts))(*[vr for vr, _ in texts])
            vals = (ctypes.c_char_p * len(texts))(*[str(v).encode("utf-8") for _, v in texts])
            self._check("fmi2SetString",
                        self._function("fmi2SetString")(self._c, vrs, len(texts), vals))
        aliases = self._aliases
        for t in TYPES:
            items = [(self.variables[k].value_reference,
                      (v - aliases[k].offset) / aliases[k].scale if k in aliases else v)
                     for k, v in start_values.items()
                     if k in self.variables and self.variables[k].type is t]
            if not items:
                continue
            vrs = (ctypes.c_uint * len(items))(*[vr for vr, _ in items])
            vals = (_C_TYPES[t] * len(items))(*[v if t is VariableType.REAL else int(v)
                                               for _, v in items])
            self._check(_SET[t], self._function(_SET[t])(self._c, vrs, len(items), vals))

    def initialize(self) -> None:
        """Leave initialisation mode. An FMU that logs an error while initialising fails
        here even when ``fmi2ExitInitializationMode`` returns fmi2OK: pythonfmu slaves
        cannot return an error from initialisation, so they log it (and would refuse every
        step, which a retry policy would halve in vain)."""
        self._messages.clear()
        self._check("fmi2ExitInitializationMode",
                    self._function("fmi2ExitInitializationMode")(self._c))
        errors = self._messages.at_least(fmi2.fmi2Error)
        if errors:
            raise SubsystemError(self.name, "fmi2ExitInitializationMode", self._time,
                                 "; ".join(errors))

    def set_inputs(self) -> None:
        self._refuse_if_failed("fmi2SetReal")
        self._in_conversion.to_fmu()
        c = self._c
        for transfer, call in self._real_set:
            status = transfer.function(c, transfer.vrs, transfer.count, transfer.pointer)
            if status:
                self._check(call, status)
        held = self._held
        for k, (transfer, call) in enumerate(self._discrete_set):
            held.sending(k)
            status = transfer.function(c, transfer.vrs, transfer.count, transfer.pointer)
            if status:
                self._check(call, status)
            held.sent(k, transfer.values)

    def save_state(self) -> int:
        index = super().save_state()
        self._held.saved(index)
        return index

    def restore_state(self, index: int) -> None:
        try:
            super().restore_state(index)
        except BaseException:
            self._held.forget()
            raise
        self._held.restored(index)

    def release_state(self, index: int) -> None:
        self._held.released(index)
        super().release_state(index)

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        n = len(self._slope_names)
        if not n:
            return
        if self._set_slopes is None:
            raise SubsystemError(self.name, "fmi2SetRealInputDerivatives", self._time,
                                 "the FMU cannot interpolate inputs")
        self._slope_values[:] = self._in_conversion.rates_to_fmu(slopes)
        status = self._set_slopes(self._c, self._slope_vrs, n, self._slope_order,
                                  self._slope_pointer)
        if status:
            self._check("fmi2SetRealInputDerivatives", status)

    def expect_rollback(self, rollback: bool) -> None:
        super().expect_rollback(rollback)
        if self._c is not None:
            self.advance = self._converting(self._make_advance())

    def do_step(self, t: float, h: float) -> None:
        self._refuse_if_failed("fmi2DoStep")
        self._time = t
        status = self._do_step(self._c, t, h,
                               fmi2.fmi2False if self.rollback else fmi2.fmi2True)
        if status:
            self._check("fmi2DoStep", status)
        self._time = t + h

    def get_outputs(self) -> None:
        self._refuse_if_failed("fmi2GetReal")
        c = self._c
        for transfer, call in self._get_active:
            status = transfer.function(c, transfer.vrs, transfer.count, transfer.pointer)
            if status:
                self._check(call, status)
        self._out_conversion.to_master()

    def output_input_jacobian(self) -> np.ndarray:
        outs = self._by_name(self.outputs.names[VariableType.REAL])
        ins = self._by_name(self.inputs.names[VariableType.REAL])
        n_out, n_in = len(outs), len(ins)
        jac = np.zeros((n_out, n_in))
        if not (n_out and n_in):
            return jac
        v_unknown = (ctypes.c_uint * n_out)(*outs)
        v_known = (ctypes.c_uint * n_in)(*ins)
        seed = (ctypes.c_double * n_in)()
        column = (ctypes.c_double * n_out)()
        function = self._function("fmi2GetDirectionalDerivative")
        for j in range(n_in):
            seed[j] = 1.0
            self._check("fmi2GetDirectionalDerivative",
                        function(self._c, v_unknown, n_out, v_known, n_in, seed, column))
            seed[j] = 0.0
            jac[:, j] = column[:]
        # ∂y/∂u in master units: scale_y · (∂y_fmu/∂u_fmu) / scale_u
        return self._out_conversion.scale[:, None] * jac / self._in_conversion.scale[None, :]

    def terminate(self) -> None:
        """Free the saved states and the instance (as far as FMI 2.0 still allows after an
        error), unload the library, also when ``fmi2Instantiate`` failed, drop the hot-path
        closure and give back the unzip folder (removed with its last user). Safe to call more
        than once."""
        if self._fmu is not None and self._c is not None:
            self._release_all_states()
            try:
                # FMI 2.0: after fmi2Error only fmi2FreeInstance (or fmi2Reset) is allowed,
                # after fmi2Fatal nothing at all
                if self._failed_status < fmi2.fmi2Error:
                    self._function("fmi2Terminate")(self._c)
                if self._failed_status < fmi2.fmi2Fatal:
                    self._fmu.freeInstance()
            except Exception:  # free what can be freed
                log.warning("%s: terminating after an error", self.name, exc_info=True)
            self._c = None
        elif self._fmu is not None:  # the library loaded but fmi2Instantiate failed
            self._fmu.freeLibrary()
        self.__dict__.pop("advance", None)  # the closure calls into the library
        self._held = HeldInputs(0)
        fmi_logging.unregister(self.name, self._on_message)
        self._fmu = None
        if self._unzip is not None:
            release_unzip_folder(self._unzip)
            self._unzip = None
