"""Polynomial extrapolation of coupled outputs to the end of the next macro step.

On the uniform grid, the polynomial through the last ``order + 1`` values evaluated one step
ahead gives: order 0 ``y_n``; order 1 ``2 y_n − y_{n−1}``; order 2
``3 y_n − 3 y_{n−1} + y_{n−2}``. Until enough steps exist, the order drops to what the
history allows.
"""

from __future__ import annotations

from collections import deque

import numpy as np

_WEIGHTS = {0: (1.0,), 1: (2.0, -1.0), 2: (3.0, -3.0, 1.0)}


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
        weights = _WEIGHTS[min(self.order, len(self._values) - 1)]
        out = weights[0] * self._values[0]
        for w, v in zip(weights[1:], list(self._values)[1:], strict=False):
            out = out + w * v
        return out
