"""FMU states of the project's pythonfmu slaves (vehicle and bridge), one implementation.

A state holds the slave's physical state ``_state`` (a value: a step returns a new one and
never changes its arrays in place), a copy of its buffer block ``_buffers`` (updated in
place by every step and set call) and the parameters it was taken with (``_setup``, the
instance's :meth:`~SlaveStates._parameter_setup` once its model is built, ``None`` before).
Serialised with pickle.

pythonfmu turns an exception in ``fmi2SetFMUstate`` into fmi2Fatal, after which an instance
may not even be freed, so a state that cannot be restored (one taken before
initialisation, one of an instance with other parameters, bytes this slave did not write)
is refused by a logged error, nothing restored (docs/interface.md §5).
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Mapping

__all__ = ["SlaveStates", "check_step_start"]


class SlaveStates:
    """Mixin (before ``Fmi2Slave`` in the bases) with ``_get_fmu_state``,
    ``_set_fmu_state`` and their serialisation. The host provides ``_state``, ``_buffers``,
    ``_initialised()``, ``vars`` and ``log``, and sets ``_setup`` from
    :meth:`_parameter_setup` when its model is built."""

    _setup: tuple | None = None

    def _parameter_setup(self) -> tuple:
        """The parameters' names and values, as a state records the instance it was taken
        of."""
        from pythonfmu.enums import Fmi2Causality

        return tuple((v.name, v.getter()) for v in self.vars.values()
                     if v.causality is Fmi2Causality.parameter)

    def _refused_state(self, state: Mapping) -> str | None:
        """Why ``state`` (of ``_get_fmu_state``: ``state``, ``buffers``, ``setup``) cannot be
        restored into this instance, or None: one taken before initialisation into an
        initialised instance, or one of an instance with other parameters (a serialised
        state of another configuration), or not such a state at all."""
        if not isinstance(state, Mapping) or not {"state", "buffers", "setup"} <= set(state):
            return "not a state of this FMU"
        if not self._initialised():
            return None
        if state["state"] is None:
            return ("a state taken before initialisation cannot be restored after "
                    "fmi2ExitInitializationMode")
        if state["setup"] != self._setup:
            theirs = dict(state["setup"] or ())
            differ = [name for name, value in self._setup if theirs.get(name) != value]
            return ("the state is of an instance with other parameters ("
                    + ", ".join(differ[:5]) + ")")
        return None

    def _get_fmu_state(self) -> dict:
        return {"state": self._state, "buffers": self._buffers.copy(), "setup": self._setup}

    def _set_fmu_state(self, state: dict) -> None:
        # a state of this instance's own set-up (the master's rollback) is restored at once
        if type(state) is not dict or state.get("setup") is not self._setup:
            refused = self._refused_state(state)
            if refused:  # an exception here would be pythonfmu's fmi2Fatal
                from pythonfmu.enums import Fmi2Status

                self.log(f"fmi2SetFMUstate: {refused}; nothing restored", Fmi2Status.error)
                return
        self._state = state["state"]
        self._buffers[...] = state["buffers"]

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
        try:
            return pickle.loads(data)
        except Exception:  # not bytes this slave wrote: refused when restored
            return {}


def check_step_start(current_time: float, own_time: float) -> None:
    """Refuse a step that does not start at the slave's own time ``own_time`` [s] (where
    its last step ended, a restored state's time, or the experiment's start): FMI 2.0 steps
    a co-simulation FMU from where it is. The prescribed running motion would otherwise be
    evaluated at another time than the state it steps.

    Raises
    ------
    ValueError
        ``current_time`` differs from ``own_time`` by more than 1e-9 s (round-off of
        accumulated step sizes stays far below it).
    """
    if not math.isclose(current_time, own_time, rel_tol=1e-12, abs_tol=1e-9):
        raise ValueError(f"the step starts at t = {current_time:.9g} s, but this FMU is at "
                         f"t = {own_time:.9g} s: a step starts where the last one ended "
                         "(or at a restored state's time)")
