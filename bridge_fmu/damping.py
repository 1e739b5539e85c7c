"""Rayleigh damping C = α·M + β·K from two target modal damping ratios."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["DEFAULT_DAMPING", "RayleighDamping"]


@dataclass(frozen=True)
class RayleighDamping:
    """Damping ratios ζ1, ζ2 reached exactly at the frequencies f1, f2 [Hz].

    Between f1 and f2 the modal damping is below the targets, least at √(f1·f2), where it is
    2ζ√(f1·f2)/(f1 + f2) for equal targets ζ (1.35 % for the default 2 % at 1.5 and 10 Hz);
    outside it grows.
    """

    ratios: tuple[float, float] = (0.02, 0.02)
    frequencies_hz: tuple[float, float] = (1.5, 10.0)

    def __post_init__(self) -> None:
        f1, f2 = self.frequencies_hz
        if not (0 < f1 < f2) or min(self.ratios) < 0:
            raise ValueError("Rayleigh damping needs 0 < f1 < f2 and non-negative ratios")

    def coefficients(self) -> tuple[float, float]:
        """(α [1/s], β [s]) with 2ζ_i·ω_i = α + β·ω_i² at both targets."""
        w1, w2 = (2.0 * math.pi * f for f in self.frequencies_hz)
        z1, z2 = self.ratios
        beta = 2.0 * (z2 * w2 - z1 * w1) / (w2**2 - w1**2)
        alpha = 2.0 * z1 * w1 - beta * w1**2
        return alpha, beta

    def ratio_at(self, frequency_hz: float) -> float:
        """Modal damping ratio at a frequency [Hz]."""
        alpha, beta = self.coefficients()
        w = 2.0 * math.pi * frequency_hz
        return 0.5 * (alpha / w + beta * w)


#: Default: 2 % at 1.5 Hz and 10 Hz (prestressed concrete, EN 1998-2 Table 4.1; see
#: docs/bridge.md).
DEFAULT_DAMPING = RayleighDamping()
