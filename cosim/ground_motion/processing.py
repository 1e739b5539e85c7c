"""Signal processing of acceleration histories: baseline correction, band-pass, resampling.

Every function takes samples on a uniform grid t_k = k·dt (axis 0) and returns new arrays; the
inputs are not changed. Arrays may be one component, shape (n,), or several, shape (n, m).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Literal

import numpy as np
from numpy.polynomial import polynomial as P

BaselineTarget = Literal["acceleration", "velocity", "displacement"]


def integrate(acc: np.ndarray, dt_s: float) -> np.ndarray:
    """Running trapezoidal integral from zero at t = 0, along axis 0 (same shape)."""
    from scipy.integrate import cumulative_trapezoid  # on first use: slow to import

    return cumulative_trapezoid(np.asarray(acc, dtype=float), dx=dt_s, axis=0, initial=0.0)


def baseline_correct(
    acc: np.ndarray, dt_s: float, order: int = 1, target: BaselineTarget = "acceleration"
) -> np.ndarray:
    """Remove a polynomial baseline fitted by least squares to acceleration, velocity or
    displacement.

    A polynomial p(t) of degree ``order`` is fitted to the chosen quantity (velocity and
    displacement integrated from the acceleration with the trapezoidal rule, from zero) and
    the corresponding derivative of p is subtracted from the acceleration: p itself for
    ``"acceleration"``, p′ for ``"velocity"``, p″ for ``"displacement"``.

    Parameters
    ----------
    acc
        Acceleration [m/s²], shape (n,) or (n, m).
    dt_s
        Sampling interval [s].
    order
        Polynomial degree (0 removes the mean of the target quantity). For ``"velocity"`` at
        least 1 and for ``"displacement"`` at least 2 are needed to change anything.
    target
        The quantity whose polynomial trend is removed.

    Returns
    -------
    numpy.ndarray
        The corrected acceleration [m/s²], same shape.
    """
    if order < 0:
        raise ValueError(f"baseline polynomial order must be >= 0, not {order}")
    acc = np.asarray(acc, dtype=float)
    derivative = {"acceleration": 0, "velocity": 1, "displacement": 2}.get(target)
    if derivative is None:
        raise ValueError(f"unknown baseline target {target!r}")
    quantity = acc
    for _ in range(derivative):
        quantity = integrate(quantity, dt_s)
    t = np.arange(acc.shape[0]) * dt_s
    coefficients = P.polyfit(t, quantity, order)
    if derivative:
        coefficients = P.polyder(coefficients, derivative, axis=0)
    trend = P.polyval(t, coefficients)
    return acc - (trend.T if acc.ndim > 1 else trend)


def bandpass_sos(
    dt_s: float, low_hz: float | None, high_hz: float | None, order: int = 4
) -> np.ndarray:
    """Second-order sections of a Butterworth band-pass (or high-/low-pass) filter.

    ``low_hz`` None gives a low-pass at ``high_hz``, ``high_hz`` None a high-pass at ``low_hz``.
    Corner frequencies [Hz] must lie in (0, Nyquist).
    """
    from scipy import signal  # on first use: slow to import (about 1 s)

    nyquist = 0.5 / dt_s
    corners = [f for f in (low_hz, high_hz) if f is not None]
    if not corners:
        raise ValueError("band-pass needs at least one corner frequency")
    for f in corners:
        if not 0.0 < f < nyquist:
            raise ValueError(f"corner frequency {f} Hz outside (0, {nyquist:g}) Hz")
    if low_hz is not None and high_hz is not None:
        if low_hz >= high_hz:
            raise ValueError(f"low corner {low_hz} Hz must be below high corner {high_hz} Hz")
        return signal.butter(order, [low_hz, high_hz], btype="bandpass", fs=1 / dt_s, output="sos")
    if low_hz is not None:
        return signal.butter(order, low_hz, btype="highpass", fs=1 / dt_s, output="sos")
    return signal.butter(order, high_hz, btype="lowpass", fs=1 / dt_s, output="sos")


def bandpass(
    acc: np.ndarray,
    dt_s: float,
    low_hz: float | None,
    high_hz: float | None,
    order: int = 4,
) -> np.ndarray:
    """Zero-phase Butterworth band-pass filter (forward and backward, ``sosfiltfilt``).

    The forward–backward pass squares the magnitude response, |H(f)|², of the order-``order``
    Butterworth design of :func:`bandpass_sos` and has zero phase, so peaks do not shift in
    time. Filtering is along axis 0.

    With a high-pass corner the record is padded with zeros of 1.5·order/low_hz seconds at
    both ends before filtering, the time the filter's transient needs to decay (Boore 2005),
    and cut back to its own samples afterwards. Without the padding the filter's start-up at
    the record's ends leaves a displacement drift: 37 cm at the end of the RSN 96 E–W
    component at 0.1–25 Hz (its peak displacement is 9.8 cm), against 0.9 cm with it; a
    baseline correction after filtering removes what the cut leaves.
    """
    from scipy import signal  # on first use: slow to import (about 1 s)

    sos = bandpass_sos(dt_s, low_hz, high_hz, order)
    acc = np.asarray(acc, dtype=float)
    if not low_hz:
        return signal.sosfiltfilt(sos, acc, axis=0)
    pad = int(np.ceil(1.5 * order / low_hz / dt_s))
    zeros = np.zeros((pad, *acc.shape[1:]))
    padded = np.concatenate([zeros, acc, zeros], axis=0)
    return signal.sosfiltfilt(sos, padded, axis=0, padlen=0)[pad:pad + acc.shape[0]]


def resample(
    acc: np.ndarray,
    dt_s: float,
    step_s: float,
    method: Literal["linear", "polyphase"] = "linear",
) -> np.ndarray:
    """Resample onto the grid t_j = j·step_s covering the same duration.

    Parameters
    ----------
    acc
        Samples at t_k = k·dt_s, shape (n,) or (n, m).
    dt_s, step_s
        Old and new sampling intervals [s].
    method
        ``"linear"``: linear interpolation between the samples (no anti-alias filter; with
        ``step_s > dt_s`` content above the new Nyquist frequency aliases).
        ``"polyphase"``: ``scipy.signal.resample_poly`` with the rational ratio dt/step
        (denominators up to 1000), which low-pass filters before decimating.

    Returns
    -------
    numpy.ndarray
        Samples at t_j = j·step_s for j = 0 .. floor((n−1)·dt_s/step_s).
    """
    if step_s <= 0:
        raise ValueError(f"resampling step must be positive, not {step_s}")
    acc = np.asarray(acc, dtype=float)
    n = acc.shape[0]
    count = int(np.floor((n - 1) * dt_s / step_s + 1e-9)) + 1
    if method == "linear":
        t_old = np.arange(n) * dt_s
        t_new = np.arange(count) * step_s
        if acc.ndim == 1:
            return np.interp(t_new, t_old, acc)
        return np.column_stack([np.interp(t_new, t_old, col) for col in acc.T])
    if method == "polyphase":
        from scipy import signal  # on first use: slow to import (about 1 s)

        ratio = Fraction(dt_s / step_s).limit_denominator(1000)
        out = signal.resample_poly(acc, ratio.numerator, ratio.denominator, axis=0)
        return out[:count]
    raise ValueError(f"unknown resampling method {method!r}")
