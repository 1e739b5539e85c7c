"""Convergence measures of the implicit coupling, per coupled quantity (preCICE vocabulary).

With ``x`` the coupled inputs an iteration started from, ``H(x)`` the inputs its outputs give
and ``r = H(x) − x`` the residual, restricted to the inputs a measure selects and divided by
the measure's ``scale`` (so forces and displacements can be mixed), a measure holds when

- ``absolute``:          ‖r‖ / scale < tol,
- ``relative``:          ‖r‖ / max(‖H(x)‖, floor) < tol (``floor`` 0 unless given: with it,
  a quantity whose norm lies below ``floor`` typical magnitudes is converged absolutely,
  to tol·floor·scale, instead of relative to a small value of itself),
- ``residual-relative``: ‖r‖ / ‖r_first‖ < tol (``r_first``: the first residual of the step).

Norms are Euclidean. An iteration has converged when every measure holds.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.errors import ConfigurationError

KINDS = ("absolute", "relative", "residual-relative")


@dataclass(frozen=True)
class ConvergenceMeasure:
    """One convergence criterion on the coupled inputs matching ``inputs``.

    Parameters
    ----------
    kind
        ``absolute``, ``relative`` or ``residual-relative``.
    tolerance
        Threshold of the (dimensionless after scaling) measure.
    inputs
        Glob pattern on target input names ``instance.variable`` (``"*"``: all).
    scale
        Typical magnitude of the selected quantity, in its unit; residuals are divided by it.
    floor
        ``relative`` only: the smallest reference norm ‖H(x)‖ (of the scaled selection, so in
        units of ``scale``), ≥ 0.
    """

    kind: str = "relative"
    tolerance: float = 1e-6
    inputs: str = "*"
    scale: float = 1.0
    floor: float = 0.0


class ConvergenceCheck:
    """The measures of a system resolved to index arrays of the coupling vector.

    Inputs no measure selects are checked by ``default`` (every input is checked).
    """

    def __init__(self, measures: Sequence[ConvergenceMeasure], input_names: Sequence[str],
                 default: ConvergenceMeasure | None = None) -> None:
        problems = [f"unknown convergence measure {m.kind!r} (one of {', '.join(KINDS)})"
                    for m in measures if m.kind not in KINDS]
        problems += [f"convergence measure on {m.inputs!r}: scale must be positive"
                     for m in measures if not m.scale > 0]
        problems += [f"convergence measure on {m.inputs!r}: floor must not be negative"
                     for m in measures if not m.floor >= 0]
        if problems:
            raise ConfigurationError(problems, "convergence")
        names = list(input_names)
        covered = np.zeros(len(names), dtype=bool)
        self.measures: list[ConvergenceMeasure] = []
        self.indices: list[np.ndarray] = []
        for m in measures:
            idx = np.array([k for k, n in enumerate(names) if fnmatch.fnmatchcase(n, m.inputs)],
                           dtype=np.intp)
            covered[idx] = True
            self.measures.append(m)
            self.indices.append(idx)
        if not covered.all():
            self.measures.append(default or ConvergenceMeasure())
            self.indices.append(np.flatnonzero(~covered))
        self.scale = np.ones(len(names))
        for m, idx in zip(self.measures, self.indices, strict=True):
            self.scale[idx] = m.scale
        self._kinds = [m.kind for m in self.measures]
        self._floors = [float(m.floor) for m in self.measures]
        self._any_relative = "relative" in self._kinds
        self._first: list[float] | None = None

    def start_step(self) -> None:
        """Forget the first residual (call at the start of every macro step)."""
        self._first = None

    def values(self, x: np.ndarray, x_tilde: np.ndarray) -> list[float]:
        """Return each measure's value for an iteration from ``x`` giving ``x_tilde``.

        ``x`` and ``x_tilde`` have shape (n_coupled,). The scaled residual is
        ``(x_tilde − x) / scale``, each measure's norm ``sqrt(v·v)`` of its entries gathered
        into a new array: the operations of ``numpy.linalg.norm`` on the same values.
        """
        r = x_tilde - x
        np.divide(r, self.scale, out=r)
        scaled = np.divide(x_tilde, self.scale) if self._any_relative else None
        norms = []
        for idx in self.indices:
            v = r[idx]
            norms.append(math.sqrt(v.dot(v)))
        if self._first is None:
            self._first = norms
        out = []
        for kind, idx, norm, first, floor in zip(self._kinds, self.indices, norms,
                                                 self._first, self._floors, strict=True):
            if kind == "absolute":
                out.append(norm)
            elif kind == "relative":
                v = scaled[idx]
                ref = max(math.sqrt(v.dot(v)), floor)
                out.append(norm / ref if ref > 0 else (0.0 if norm == 0 else math.inf))
            else:
                out.append(norm / first if first > 0 else 0.0)
        return out

    def converged(self, values: Sequence[float]) -> bool:
        """True when every measure's value is below its tolerance."""
        return all(v < m.tolerance for v, m in zip(values, self.measures, strict=True))
