"""Wheel–rail creep forces: Hertz ellipse, Kalker's linear theory, Shen–Hedrick–Elkins law.

All functions are vectorised over n contacts. Creepages are (ξx, ξy, φ): longitudinal and
lateral [–] and spin [1/m], of the wheel relative to the rail. Forces are those the rail exerts
on the wheel in the contact frame: (Fx [N] rolling direction, Fy [N] lateral in the contact
plane, Mz [N·m] about the contact normal).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache, cached_property
from importlib import resources

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CreepLaw",
    "hertz_semi_axes",
    "kalker_coefficients",
    "shen_hedrick_elkins",
]


#: f11, f22 ∝ a·b, f23 ∝ (a·b)^1.5, f33 ∝ (a·b)² (Kalker's dimensionless C_ij times G)
_AREA_POWERS = np.array([1.0, 1.0, 1.5, 2.0])
#: their logarithmic derivatives in N, since a·b ∝ N^(2/3)
_RATE_FACTORS = _AREA_POWERS * 2.0 / 3.0


@cache
def _tables() -> dict:
    text = resources.files("vehicle_fmu").joinpath("data", "kalker_linear_creep.toml")
    return tomllib.loads(text.read_text(encoding="utf-8"))


def _shape_parameter(side: ArrayLike, g: ArrayLike) -> NDArray:
    """Monotone abscissa p for both halves of Kalker's table: p = a/b ≤ 1, or 2 − b/a > 1."""
    g = np.asarray(g, dtype=float)
    return np.where(np.asarray(side) == "ab", g, 2.0 - g)


def kalker_coefficients(a_over_b: ArrayLike, poisson_ratio: float) -> NDArray:
    """Kalker's C11, C22, C23, C33 for ellipses of semi-axis ratio a/b, shape (n, 4).

    ``a`` is the semi-axis in the rolling direction. The table (Poisson ratios 0.25 and 0.5,
    g from 0.1 to 1 on either side) is interpolated linearly in ν and in g; ratios outside
    the table are clipped to its ends (g = 0.1).
    """
    tab = _tables()
    ratio = np.atleast_1d(np.asarray(a_over_b, dtype=float))
    p_tab = _shape_parameter(tab["side"], tab["g"])
    p = np.where(ratio <= 1.0, ratio, 2.0 - 1.0 / ratio)
    p = np.clip(p, p_tab.min(), p_tab.max())
    nu0, nu1 = tab["poisson_ratios"]
    w = (poisson_ratio - nu0) / (nu1 - nu0)
    out = np.empty((len(ratio), 4))
    for j, name in enumerate(("C11", "C22", "C23", "C33")):
        lo = np.interp(p, p_tab, tab[f"{name}_nu025"])
        hi = np.interp(p, p_tab, tab[f"{name}_nu05"])
        out[:, j] = (1.0 - w) * lo + w * hi
    return out


def hertz_semi_axes(
    normal_force: ArrayLike,
    curvature_a: float,
    curvature_b: float,
    young_modulus: float,
    poisson_ratio: float,
) -> tuple[NDArray, NDArray]:
    """Semi-axes (a, b) [m] of the Hertz contact ellipse of two identical elastic bodies.

    Parameters
    ----------
    normal_force
        N [N], shape (n,); non-positive values give zero semi-axes.
    curvature_a, curvature_b
        A and B [1/m]: half the sums of the principal relative curvatures in the rolling
        direction (a) and across it (b).
    young_modulus, poisson_ratio
        E [Pa] and ν of both bodies.

    Notes
    -----
    c = [1.5·N·(1 − ν²)/(E·(A + B))]^(1/3), cos θ = |B − A|/(A + B); the semi-axis along the
    direction of the smaller curvature is m·c, the other n·c (table in reference README §3).
    """
    hz = _tables()["hertz"]
    n_force = np.clip(np.atleast_1d(np.asarray(normal_force, dtype=float)), 0.0, None)
    total = curvature_a + curvature_b
    c = np.cbrt(1.5 * n_force * (1.0 - poisson_ratio**2) / (young_modulus * total))
    theta = np.degrees(np.arccos(abs(curvature_b - curvature_a) / total))
    m = np.interp(theta, hz["theta_deg"], hz["m"])
    n = np.interp(theta, hz["theta_deg"], hz["n"])
    if curvature_a <= curvature_b:
        return m * c, n * c
    return n * c, m * c


def shen_hedrick_elkins(
    creepage: NDArray,
    coefficients: NDArray,
    normal_force: NDArray,
    friction: float,
    coefficient_rates: NDArray | None = None,
) -> tuple[NDArray, ...]:
    """Saturated creep forces and their derivatives with respect to the creepages.

    Parameters
    ----------
    creepage
        (ξx, ξy, φ) per contact, shape (n, 3); φ in [1/m].
    coefficients
        Kalker's f11, f22, f23, f33 [N, N, N·m, N·m²], shape (n, 4).
    normal_force
        N [N], shape (n,); contacts with N ≤ 0 transmit nothing.
    friction
        Coulomb coefficient μ.
    coefficient_rates
        ∂(f11, f22, f23, f33)/∂N, shape (n, 4); when given, ∂(Fx, Fy, Mz)/∂N is returned too.

    Returns
    -------
    forces
        (Fx, Fy, Mz) on the wheel, shape (n, 3).
    jacobian
        ∂(Fx, Fy, Mz)/∂(ξx, ξy, φ), shape (n, 3, 3).
    normal_rate
        ∂(Fx, Fy, Mz)/∂N, shape (n, 3) (only with ``coefficient_rates``).

    Notes
    -----
    Linear forces Fx = −f11ξx, Fy = −f22ξy − f23φ, Mz = f23ξy − f33φ; with
    F′ = √(Fx² + Fy²) and u = F′/(μN), all three are scaled by ε = 1 − u/3 + u²/27 for u ≤ 3
    and ε = 1/u beyond (Shen, Hedrick & Elkins 1983), a smooth (C¹) function of u.
    """
    f11, f22, f23, f33 = coefficients.T
    xi_x, xi_y, spin = creepage.T
    n = len(f11)
    # linear (Kalker) forces and their constant creepage Jacobian `lin`
    fx = -f11 * xi_x
    fy = -f22 * xi_y - f23 * spin
    mz = f23 * xi_y - f33 * spin
    lin = np.zeros((n, 3, 3))
    lin[:, 0, 0] = -f11
    lin[:, 1, 1], lin[:, 1, 2] = -f22, -f23
    lin[:, 2, 1], lin[:, 2, 2] = f23, -f33
    f_lin = np.column_stack([fx, fy, mz])
    limit = friction * np.maximum(normal_force, 0.0)
    on = limit > 0.0
    resultant = np.hypot(fx, fy)
    safe_limit = np.where(on, limit, 1.0)
    u = resultant / safe_limit
    small = u <= 3.0
    u_big = np.maximum(u, 3.0)
    eps = np.where(small, 1.0 - u / 3.0 + u**2 / 27.0, 1.0 / u_big)
    deps_du = np.where(small, -1.0 / 3.0 + 2.0 * u / 27.0, -1.0 / u_big**2)
    moving = resultant > 0.0
    safe_res = np.where(moving, resultant, 1.0)
    # ∂F'/∂ξ = (Fx·lin[0] + Fy·lin[1])/F' = (−f11·Fx, −f22·Fy, −f23·Fy)/F'
    dres = np.column_stack([-f11 * fx, -f22 * fy, -f23 * fy]) * (
        np.where(moving, 1.0 / safe_res, 0.0) * (deps_du / safe_limit))[:, None]
    jac = eps[:, None, None] * lin + f_lin[:, :, None] * dres[:, None, :]
    scale = np.where(on, eps, 0.0)
    forces = scale[:, None] * f_lin
    jac *= on[:, None, None]
    if coefficient_rates is None:
        return forces, jac
    r11, r22, r23, r33 = coefficient_rates.T
    lin_rate = np.column_stack([-r11 * xi_x, -r22 * xi_y - r23 * spin, r23 * xi_y - r33 * spin])
    res_rate = np.where(moving, (fx * lin_rate[:, 0] + fy * lin_rate[:, 1]) / safe_res, 0.0)
    safe_n = np.where(on, normal_force, 1.0)
    u_rate = res_rate / safe_limit - u / safe_n
    normal_rate = eps[:, None] * lin_rate + f_lin * (deps_du * u_rate)[:, None]
    return forces, jac, normal_rate * on[:, None]


@dataclass(frozen=True)
class CreepLaw:
    """Creep forces of wheels of one radius on rails of one crown radius.

    Parameters
    ----------
    wheel_radius
        Nominal rolling radius r0 [m] (curvature of the wheel in the rolling direction).
    rail_crown_radius
        Transverse radius of the rail head [m] (the wheel tread is conical, i.e. flat
        across): together they size the Hertz ellipse.
    young_modulus, poisson_ratio
        Elastic constants of wheel and rail steel.
    friction
        Coulomb coefficient μ.
    scale
        Factor on all Kalker coefficients (1 for the physical law).
    """

    wheel_radius: float
    rail_crown_radius: float
    young_modulus: float
    poisson_ratio: float
    friction: float
    scale: float = 1.0

    @property
    def shear_modulus(self) -> float:
        """G = E/(2(1 + ν)) [Pa]."""
        return self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @cached_property
    def _ellipse(self) -> tuple[float, float, float, NDArray]:
        """Constants of the contact ellipse: (size factor k with c = (k·N)^(1/3), semi-axis
        factors of a and b, Kalker's C11, C22, C23, C33 at its fixed shape)."""
        curv_a, curv_b = 0.5 / self.wheel_radius, 0.5 / self.rail_crown_radius
        total = curv_a + curv_b
        size = 1.5 * (1.0 - self.poisson_ratio**2) / (self.young_modulus * total)
        a, b = hertz_semi_axes(1.0 / size, curv_a, curv_b, self.young_modulus,
                               self.poisson_ratio)
        cij = kalker_coefficients(a / b, self.poisson_ratio)[0]
        return size, float(a[0]), float(b[0]), cij

    def coefficients(self, normal_force: ArrayLike) -> NDArray:
        """Kalker's f11, f22, f23, f33 at normal forces N [N], shape (n, 4).

        The ellipse's shape (a/b, hence Kalker's C_ij) does not depend on N; only its size
        c = (k·N)^(1/3) does (:func:`hertz_semi_axes`), so the shape is evaluated once.
        """
        size, m_a, m_b, cij = self._ellipse
        c = np.cbrt(size * np.maximum(np.atleast_1d(np.asarray(normal_force, dtype=float)), 0.0))
        ab = (m_a * c) * (m_b * c)
        return ab[:, None] ** _AREA_POWERS * (self.shear_modulus * self.scale * cij)

    def forces(self, creepage: NDArray, normal_force: NDArray) -> tuple[NDArray, ...]:
        """Saturated (Fx, Fy, Mz), their creepage Jacobian (n, 3, 3) and their derivative with
        respect to the normal force (n, 3); see :func:`shen_hedrick_elkins`.

        The ellipse's shape does not depend on N and its size grows as N^(1/3), so
        f11, f22 ∝ N^(2/3), f23 ∝ N and f33 ∝ N^(4/3): the rates are exact.
        """
        normal = np.asarray(normal_force, dtype=float)
        coeff = self.coefficients(normal)
        safe = np.where(normal > 0, normal, 1.0)
        rates = coeff * _RATE_FACTORS / safe[:, None]
        return shen_hedrick_elkins(creepage, coeff, normal, self.friction, rates)
