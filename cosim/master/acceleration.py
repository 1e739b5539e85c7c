"""Accelerations of the implicit coupling iteration: strategies chosen by name or as objects.

The coupling vector ``x`` holds the connected Real inputs. One coupling iteration maps it to
``H(x)`` (the inputs the subsystems' outputs give after a step from ``x``); the residual is
``r = H(x) − x``. An acceleration proposes the next ``x`` from ``x`` and ``H(x)``.

Contract: ``initialize(n, scale, problem)`` once; per macro step ``start_step()``, then
``update(x, x_tilde)`` after every iteration that did not converge, then
``end_step(iterations, converged)``. ``scale`` (shape (n,)) divides residuals where they are
combined across quantities; ``problem`` offers ``interface_jacobian()`` (used by Newton).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.errors import ConfigurationError


class Acceleration:
    """Base class: plain fixed-point iteration ``x ← H(x)``."""

    name = "none"

    def initialize(self, n: int, scale: np.ndarray, problem: Any = None) -> None:
        """Prepare for coupling vectors of length ``n`` with residual scaling ``scale``."""
        self.n = n
        self.scale = np.asarray(scale, dtype=float) if len(scale) else np.ones(n)
        self.problem = problem

    def start_step(self) -> None:
        """A new macro step begins (a new fixed-point problem)."""

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        """Return the next iterate from ``x`` and ``x_tilde = H(x)``."""
        return x_tilde.copy()

    def end_step(self, iterations: int, converged: bool) -> None:
        """The macro step ended after ``iterations`` iterations."""


class NoAcceleration(Acceleration):
    """Plain fixed-point iteration (converges iff the spectral radius of H' is below one)."""


class ConstantRelaxation(Acceleration):
    """``x ← x + ω·r``: iteration matrix ``(1 − ω)·I + ω·H'``."""

    name = "constant"

    def __init__(self, omega: float = 0.5) -> None:
        if not 0.0 < omega <= 1.0:
            raise ConfigurationError([f"relaxation factor {omega} is not in (0, 1]"],
                                     "acceleration")
        self.omega = omega

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        return x + self.omega * (x_tilde - x)


class Aitken(Acceleration):
    """Dynamic relaxation ``x ← x + ω_k·r_k`` with Aitken's ω on scaled residuals.

    ``ω_k = −ω_{k−1}·r_{k−1}ᵀ(r_k − r_{k−1}) / ‖r_k − r_{k−1}‖²``; the first iteration of a
    step uses ``min(ω_init, |ω|)`` of the previous step.
    """

    name = "aitken"

    def __init__(self, omega_init: float = 0.5) -> None:
        self.omega_init = omega_init
        self.omega = omega_init

    def start_step(self) -> None:
        self._previous: np.ndarray | None = None

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = x_tilde - x
        scaled = r / self.scale
        if self._previous is None:
            self.omega = min(self.omega_init, abs(self.omega))
        else:
            dr = scaled - self._previous
            denominator = float(dr @ dr)
            if denominator > 0:
                self.omega = -self.omega * float(self._previous @ dr) / denominator
        self._previous = scaled
        return x + self.omega * r


def make_acceleration(name: str, **options: Any) -> Acceleration:
    """Build an acceleration by name: none, constant, aitken, iqn-ils, newton."""
    from cosim.master.iqn import IQNILS
    from cosim.master.newton import InterfaceNewton

    table = {"none": NoAcceleration, "constant": ConstantRelaxation, "aitken": Aitken,
             "iqn-ils": IQNILS, "newton": InterfaceNewton}
    if name not in table:
        raise ConfigurationError([f"unknown acceleration {name!r} (one of {', '.join(table)})"],
                                 "acceleration")
    return table[name](**options)
