"""Interface-Jacobian Newton: ``x ← x + (I − H')⁻¹·r`` for ``r = H(x) − x``.

``H'`` (shape (n, n)) comes from the coupling problem's ``interface_jacobian()``: the chain
rule over the subsystems' output–input sensitivities, from directional derivatives where the
subsystem provides them, else finite differences with rollback. The LU factors are reused
across iterations and macro steps and refreshed when convergence slows: when a scaled
residual norm falls by less than ``slow_rate`` per iteration, or a step needed more than
``refresh_after`` iterations. For a linear ``H`` with an exact ``H'`` one update is exact.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from cosim.master.acceleration import Acceleration


class InterfaceNewton(Acceleration):
    """Newton (or, with a reused Jacobian, chord) iteration on the interface residual."""

    name = "newton"

    def __init__(self, slow_rate: float = 0.3, refresh_after: int = 3) -> None:
        self.slow_rate = slow_rate
        self.refresh_after = refresh_after
        self._lu = None
        self._refresh = True
        self.jacobian_evaluations = 0

    def initialize(self, n: int, scale: np.ndarray, problem: Any = None) -> None:
        """As :meth:`Acceleration.initialize`; the factors of an earlier problem are dropped
        (``jacobian_evaluations`` counts on)."""
        super().initialize(n, scale, problem)
        self._lu = None
        self._refresh = True

    def start_step(self) -> None:
        self._last_norm: float | None = None

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = x_tilde - x
        norm = float(np.linalg.norm(r / self.scale))
        if self._last_norm is not None and norm > self.slow_rate * self._last_norm:
            self._refresh = True
        self._last_norm = norm
        if self._lu is None or self._refresh:
            jacobian = np.asarray(self.problem.interface_jacobian(), dtype=float)
            self._lu = lu_factor(np.eye(self.n) - jacobian)
            self._refresh = False
            self.jacobian_evaluations += 1
        return x + lu_solve(self._lu, r)

    def end_step(self, iterations: int, converged: bool) -> None:
        if iterations > self.refresh_after or not converged:
            self._refresh = True
