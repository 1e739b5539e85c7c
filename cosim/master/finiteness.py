"""Every Real output the master receives must be finite: NaN or infinity stops the run.

A diverging subsystem often keeps returning fmi2OK while its outputs turn into NaN or
infinity; passed on, they would poison every other subsystem and the results without any
error. The schemes therefore screen the whole Real output buffer once per transfer (after
each macro step, and after each iteration of an implicit step): the sum ``y·1`` (one BLAS dot
product) is finite exactly when every entry is finite, unless the sum overflows (entries near
1.8e308), in which case ``np.isfinite(y).all()`` decides. The dot product takes 0.35–0.5 µs
for 30 outputs, about half of ``np.isfinite(y).all()``; with the call, about 1 µs per
transfer on the (loaded) development machine.

When an entry is not finite, :class:`NonFiniteOutputError` names the subsystem that produced
it, the call that returned it, the time and every offending variable with its value. In a
Gauss–Seidel sweep a non-finite output of one subsystem reaches the inputs of those after it
in the same sweep; the first subsystem in the sweep order holding a non-finite output is the
one that produced it, and that is the one named.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from cosim.errors import SubsystemError
from cosim.master.coupling import CoupledSystem
from cosim.master.variables import VariableType

REAL = VariableType.REAL


class NonFiniteOutputError(SubsystemError):
    """A subsystem returned NaN or infinite outputs.

    Attributes
    ----------
    values
        ``(variable, value)`` pairs of the offending outputs of the named subsystem.
    others
        ``instance.variable`` names of non-finite outputs of other subsystems (in a
        Gauss–Seidel sweep, reached through the named one).
    """

    def __init__(self, instance: str, call: str, time: float,
                 values: Sequence[tuple[str, float]], others: Sequence[str] = ()) -> None:
        self.values = list(values)
        self.others = list(others)
        listed = ", ".join(f"{name} = {value!r}" for name, value in self.values)
        plural = "s" if len(self.values) != 1 else ""
        tail = f" (also non-finite after it: {', '.join(self.others)})" if self.others else ""
        super().__init__(instance, call, time,
                         f"returned non-finite output{plural} {listed}{tail}")


_ONES: dict[int, np.ndarray] = {}


def outputs_are_finite(values: np.ndarray) -> bool:
    """True when every entry of the 1-D float array ``values`` is finite (cheap screen first)."""
    ones = _ONES.get(len(values))
    if ones is None:
        ones = _ONES.setdefault(len(values), np.ones(len(values)))
    if math.isfinite(values.dot(ones)):
        return True
    return bool(np.isfinite(values).all())


def check_finite_outputs(system: CoupledSystem, time: float,
                         order: Sequence[int] | None = None) -> None:
    """Raise :class:`NonFiniteOutputError` if any Real output of ``system`` is not finite.

    Parameters
    ----------
    system
        The coupled system; its Real output buffer is checked.
    time
        Simulation time the outputs belong to [s].
    order
        Subsystem indices in the order they were stepped (Gauss–Seidel); the first one with a
        non-finite output is named. Declaration order by default.
    """
    y = system.outputs[REAL]
    if outputs_are_finite(y):
        return
    raise non_finite_error(system, time, order)


def output_screen(system: CoupledSystem) -> Callable[..., None]:
    """Return ``screen(time, order=None)``: :func:`check_finite_outputs` bound to the
    buffers of ``system`` (the hot path of the schemes: one dot product per call)."""
    y = system.outputs[REAL]
    ones = np.ones(len(y))
    dot = y.dot
    isfinite = math.isfinite

    def screen(time: float, order: Sequence[int] | None = None) -> None:
        if not isfinite(dot(ones)) and not np.isfinite(y).all():
            raise non_finite_error(system, time, order)

    return screen


def non_finite_error(system: CoupledSystem, time: float,
                     order: Sequence[int] | None = None) -> NonFiniteOutputError:
    """Build the error for the non-finite Real outputs of ``system`` (there must be one)."""
    y = system.outputs[REAL]
    bad = ~np.isfinite(y)
    order = range(len(system.subsystems)) if order is None else order
    names = system.output_names[REAL]
    culprit = next(i for i in order if bad[system.blocks[i].outputs[REAL]].any())
    sl = system.blocks[culprit].outputs[REAL]
    sub = system.subsystems[culprit]
    own = [(names[k].split(".", 1)[1], float(y[k]))
           for k in np.flatnonzero(bad) if sl.start <= k < sl.stop]
    others = [names[k] for k in np.flatnonzero(bad) if not sl.start <= k < sl.stop]
    return NonFiniteOutputError(sub.name, sub.output_call, time, own, others)
