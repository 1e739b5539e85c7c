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

Each coupled input has exactly one measure, and so one scale (which the accelerations and
the finite-difference steps use too): measures whose patterns select the same input are
refused; inputs no measure selects take the default measure. A measure that selects no
input (as the vehicle measures of a run without vehicles) is logged as a warning and
always holds.
"""

from __future__ import annotations

import fnmatch
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.errors import ConfigurationError

log = logging.getLogger(__name__)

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
        Glob pattern on target input names ``instance.variable`` (``"*"``: all); it must
        select no input another measure of the same check selects.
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

    Inputs no measure selects are checked by ``default`` (every input is checked). Two
    measures selecting the same input are refused with a :class:`ConfigurationError` naming
    both patterns and the inputs; a measure selecting nothing is logged as a warning.
    """

    def __init__(self, measures: Sequence[ConvergenceMeasure], input_names: Sequence[str],
                 default: ConvergenceMeasure | None = None) -> None:
        problems = [f"unknown convergence measure {m.kind!r} (one of {', '.join(KINDS)})"
                    for m in measures if m.kind not in KINDS]
        problems += [f"convergence measure on {m.inputs!r}: scale must be positive"
                     for m in measures if not m.scale > 0]
        problems += [f"convergence measure on {m.inputs!r}: floor must not be negative"
                     for m in measures if not m.floor >= 0]
        problems += [f"convergence measure on {m.inputs!r}: tolerance must be positive, got "
                     f"{m.tolerance!r}" for m in (*measures, *([default] if default else []))
                     if not m.tolerance > 0]
        if problems:
            raise ConfigurationError(problems, "convergence")
        names = list(input_names)
        covered = np.zeros(len(names), dtype=bool)
        owner = np.full(len(names), -1, dtype=np.intp)
        overlaps: dict[tuple[int, int], list[str]] = {}
        self.measures: list[ConvergenceMeasure] = []
        self.indices: list[np.ndarray] = []
        for j, m in enumerate(measures):
            idx = np.array([k for k, n in enumerate(names) if fnmatch.fnmatchcase(n, m.inputs)],
                           dtype=np.intp)
            for k in idx[owner[idx] >= 0]:
                overlaps.setdefault((int(owner[k]), j), []).append(names[k])
            owner[idx[owner[idx] < 0]] = j
            covered[idx] = True
            self.measures.append(m)
            self.indices.append(idx)
        if overlaps:
            raise ConfigurationError(
                [f"convergence measures {a + 1} on {measures[a].inputs!r} and {b + 1} on "
                 f"{measures[b].inputs!r} both select {_listed(shared)}: every input takes "
                 "one measure (one scale)" for (a, b), shared in overlaps.items()],
                "convergence")
        empty = [m.inputs for m, idx in zip(self.measures, self.indices, strict=True)
                 if not len(idx)]
        if empty:
            log.warning("convergence measure%s on %s select%s no coupled Real input (always "
                        "holds)", "s" if len(empty) > 1 else "", ", ".join(map(repr, empty)),
                        "" if len(empty) > 1 else "s")
        if not covered.all():
            self.measures.append(default or ConvergenceMeasure())
            self.indices.append(np.flatnonzero(~covered))
        self.scale = np.ones(len(names))
        for m, idx in zip(self.measures, self.indices, strict=True):
            self.scale[idx] = m.scale
        self._kinds = [m.kind for m in self.measures]
        self._floors = [float(m.floor) for m in self.measures]
        # the measures' entries one after the other, for one compiled call; numba is
        # imported with the first check (the command line's parser imports this module)
        from cosim.master.vector_kernel import measure_norms

        self._measure_norms = measure_norms
        self._order = np.concatenate([np.zeros(0, dtype=np.intp), *self.indices]).astype(
            np.intp)
        self._bounds = np.cumsum([0] + [len(idx) for idx in self.indices], dtype=np.int64)
        self._relative = np.array([k == "relative" for k in self._kinds], dtype=bool)
        self._first: list[float] | None = None

    def start_step(self) -> None:
        """Forget the first residual (call at the start of every macro step)."""
        self._first = None

    def values(self, x: np.ndarray, x_tilde: np.ndarray) -> list[float]:
        """Return each measure's value for an iteration from ``x`` giving ``x_tilde``.

        ``x`` and ``x_tilde`` have shape (n_coupled,). The scaled residual is
        ``(x_tilde − x) / scale``, each measure's norm ``sqrt(v·v)`` of its entries gathered
        in order: the operations of ``numpy.linalg.norm`` on the same values, in one
        compiled call (:func:`~cosim.master.vector_kernel.measure_norms`).
        """
        norms, references = self._measure_norms(np.asarray(x, dtype=float),
                                                np.asarray(x_tilde, dtype=float),
                                                self.scale, self._order, self._bounds,
                                                self._relative)
        norms, references = norms.tolist(), references.tolist()
        if self._first is None:
            self._first = norms
        out = []
        for kind, norm, reference, first, floor in zip(self._kinds, norms, references,
                                                       self._first, self._floors, strict=True):
            if kind == "absolute":
                out.append(norm)
            elif kind == "relative":
                ref = max(reference, floor)
                out.append(norm / ref if ref > 0 else (0.0 if norm == 0 else math.inf))
            else:
                out.append(norm / first if first > 0 else 0.0)
        return out

    def converged(self, values: Sequence[float]) -> bool:
        """True when every measure's value is below its tolerance."""
        return all(v < m.tolerance for v, m in zip(values, self.measures, strict=True))


def _listed(names: Sequence[str], shown: int = 3) -> str:
    """``'a', 'b', 'c' and 2 more``: the first ``shown`` of ``names`` and how many else."""
    text = ", ".join(map(repr, names[:shown]))
    return text + (f" and {len(names) - shown} more" if len(names) > shown else "")
