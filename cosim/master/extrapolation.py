"""Polynomial extrapolation of coupled outputs to the end of the next macro step.

On the uniform grid, the polynomial through the last ``order + 1`` values evaluated one step
ahead gives: order 0 ``y_n``; order 1 ``2 y_n − y_{n−1}``; order 2
``3 y_n − 3 y_{n−1} + y_{n−2}``. Until enough steps exist, the order drops to what the
history allows.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

_WEIGHTS = {0: (1.0,), 1: (2.0, -1.0), 2: (3.0, -3.0, 1.0)}


def extrapolated(values: Sequence[np.ndarray]) -> np.ndarray:
    """One grid step beyond the newest of ``values`` (newest first, one to three of them,
    equally spaced) by the polynomial through them, as a new array."""
    weights = _WEIGHTS[len(values) - 1]
    out = weights[0] * values[0]
    for w, v in zip(weights[1:], values[1:], strict=True):
        out = out + w * v
    return out


class OutputHistory:
    """The last values of a vector on the macro-step grid, newest first."""

    def __init__(self, order: int) -> None:
        if order not in _WEIGHTS:
            raise ValueError(f"extrapolation order must be 0, 1 or 2, not {order}")
        self.order = order
        self._values: deque[np.ndarray] = deque(maxlen=order + 1)

    def push(self, values: np.ndarray) -> None:
        """Record the values at the newest grid point (copied)."""
        self._values.appendleft(np.array(values, copy=True))

    def extrapolate(self) -> np.ndarray:
        """Estimate the values one step after the newest recorded point."""
        return extrapolated(list(self._values))
