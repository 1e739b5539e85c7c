"""Compiled vector operations of a coupling iteration on the master's buffers.

Each is a handful of NumPy operations on the coupling vector (about a thousand entries in a
train–bridge run), taken several times an iteration; inside a run each NumPy call costs a
few microseconds however short, so they are one compiled call each here, with the same
IEEE operations on the same operands (the same values, bit for bit; products and sums
rounded separately, as NumPy's):

- :func:`connected_values`: the values the connections give, ``scale · outputs[source] +
  offset`` (:meth:`cosim.master.coupling.CoupledSystem.coupled_inputs`);
- :func:`sweep_reals`: a block's Real inputs in a Gauss–Seidel sweep, the fresh outputs
  where their source has stepped, the iterate elsewhere
  (:meth:`cosim.master.coupling.SweepInputs.apply`);
- :func:`measure_norms`: the convergence measures' norms of the scaled residual and of the
  scaled ``H(x)`` (:meth:`cosim.master.convergence.ConvergenceCheck.values`), each the
  square root of the dot product of its entries gathered in order (BLAS ``ddot``, as
  NumPy's ``v.dot(v)``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["connected_values", "measure_norms", "sweep_reals"]


@njit(cache=True)
def connected_values(outputs, source, scale, offset):
    """``scale[i] · outputs[source[i]] + offset[i]`` for every connection i, a new array."""
    n = source.shape[0]
    out = np.empty(n)
    for i in range(n):
        value = outputs[source[i]] * scale[i]
        out[i] = value + offset[i]
    return out


@njit(cache=True)
def sweep_reals(inputs, outputs, fresh, source, scale, offset, held, x):
    """``inputs[fresh[i]] = scale[i] · outputs[source[i]] + offset[i]`` (the inputs whose
    source has stepped in the sweep) and ``inputs[held[j]] = x[held[j]]`` (the others)."""
    for i in range(fresh.shape[0]):
        value = outputs[source[i]] * scale[i]
        inputs[fresh[i]] = value + offset[i]
    for j in range(held.shape[0]):
        k = held[j]
        inputs[k] = x[k]


@njit(cache=True)
def measure_norms(x, x_tilde, scale, order, bounds, relative):
    """Per measure m, the entries ``order[bounds[m]:bounds[m + 1]]`` of the coupling
    vector: the Euclidean norm of the scaled residual ``(x_tilde − x) / scale`` and, where
    ``relative[m]``, that of ``x_tilde / scale`` (else 0). Returns ``(norms, references)``,
    each (m,)."""
    m = bounds.shape[0] - 1
    norms = np.zeros(m)
    references = np.zeros(m)
    for k in range(m):
        lo, hi = bounds[k], bounds[k + 1]
        if hi == lo:
            continue
        v = np.empty(hi - lo)
        for i in range(hi - lo):
            j = order[lo + i]
            v[i] = (x_tilde[j] - x[j]) / scale[j]
        norms[k] = math.sqrt(np.dot(v, v))
        if relative[k]:
            for i in range(hi - lo):
                j = order[lo + i]
                v[i] = x_tilde[j] / scale[j]
            references[k] = math.sqrt(np.dot(v, v))
    return norms, references
