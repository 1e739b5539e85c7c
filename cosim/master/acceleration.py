"""Accelerations of the implicit coupling iteration: strategies chosen by name or as objects.

The coupling vector ``x`` holds the connected Real inputs. One coupling iteration maps it to
``H(x)`` (the inputs the subsystems' outputs give after a step from ``x``); the residual is
``r = H(x) − x``. An acceleration proposes the next ``x`` from ``x`` and ``H(x)``.

Contract: ``initialize(n, scale, problem)`` once per run (it starts the acceleration
afresh: nothing learnt on an earlier problem is kept); per macro step ``start_step()``, then
``update(x, x_tilde)`` after every iteration that did not converge, then
``end_step(iterations, converged)``. ``scale`` (shape (n,)) divides residuals where they are
combined across quantities; ``problem`` offers ``interface_jacobian()`` (used by Newton) and
may offer ``forward``, a boolean mask (n,) of the entries a Gauss–Seidel sweep overwrites
with fresh outputs of subsystems earlier in the sweep (the relaxations take ``H(x)`` there:
only the other entries are the fixed-point problem).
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
        forward = getattr(problem, "forward", None)
        forward = np.zeros(n, dtype=bool) if forward is None else np.asarray(forward, bool)
        if forward.shape != (n,):
            raise ValueError(f"forward mask must have shape ({n},), got {forward.shape}")
        self.held = np.flatnonzero(~forward)
        """Indices of the entries the next evaluation reads from ``x`` (all but the
        problem's ``forward`` ones)."""
        self.fresh = np.flatnonzero(forward)
        """Indices of the entries a Gauss–Seidel sweep forms from fresh outputs."""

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
    """``x ← x + ω·r``: iteration matrix ``(1 − ω)·I + ω·H'``.

    Entries a Gauss–Seidel sweep forms from fresh outputs (the problem's ``forward``) take
    ``H(x)`` unrelaxed: the sweep never reads them from ``x``, and relaxing them would only
    make their convergence measure lag behind the solution (a forward chain, exact after
    one sweep, would take some 35 iterations to 1e-10 with ω = 0.5 instead of 2).
    """

    name = "constant"

    def __init__(self, omega: float = 0.5) -> None:
        if not 0.0 < omega <= 1.0:
            raise ConfigurationError([f"relaxation factor {omega} is not in (0, 1]"],
                                     "acceleration")
        self.omega = omega

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        out = x + self.omega * (x_tilde - x)
        out[self.fresh] = x_tilde[self.fresh]
        return out


class Aitken(Acceleration):
    """Dynamic relaxation ``x ← x + ω_k·r_k`` with Aitken's ω on scaled residuals.

    ``ω_k = −ω_{k−1}·r_{k−1}ᵀ(r_k − r_{k−1}) / ‖r_k − r_{k−1}‖²``; the first iteration of a
    step uses ``min(ω_init, |ω|)`` of the previous step. As for
    :class:`ConstantRelaxation`, the entries of a Gauss–Seidel sweep's fresh outputs take
    ``H(x)``, and ω is that of the residual of the other entries, the fixed-point problem
    the sweep iterates on.
    """

    name = "aitken"

    def __init__(self, omega_init: float = 0.5) -> None:
        self.omega_init = omega_init
        self.omega = omega_init

    def initialize(self, n: int, scale: np.ndarray, problem: Any = None) -> None:
        """As :meth:`Acceleration.initialize`; ω starts again from ``omega_init``."""
        super().initialize(n, scale, problem)
        self.omega = self.omega_init

    def start_step(self) -> None:
        self._previous: np.ndarray | None = None

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = x_tilde - x
        held = self.held
        scaled = r[held] / self.scale[held]
        if self._previous is None:
            self.omega = min(self.omega_init, abs(self.omega))
        else:
            dr = scaled - self._previous
            denominator = float(dr @ dr)
            if denominator > 0:
                self.omega = -self.omega * float(self._previous @ dr) / denominator
        self._previous = scaled
        out = x + self.omega * r
        out[self.fresh] = x_tilde[self.fresh]
        return out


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
