"""Wheel–rail creep forces: Hertz ellipse, Kalker's linear theory, Shen–Hedrick–Elkins law.

All functions are vectorised over n contacts. Creepages are (ξx, ξy, φ): longitudinal and
lateral [–] and spin [1/m], of the wheel relative to the rail. Forces are those the rail exerts
on the wheel in the contact frame: (Fx [N] rolling direction, Fy [N] lateral in the contact
plane, Mz [N·m] about the contact normal).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CreepLaw",
    "hertz_semi_axes",
    "kalker_coefficients",
    "shen_hedrick_elkins",
]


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
    n = len(f11)
    lin = np.zeros((n, 3, 3))
    lin[:, 0, 0] = -f11
    lin[:, 1, 1], lin[:, 1, 2] = -f22, -f23
    lin[:, 2, 1], lin[:, 2, 2] = f23, -f33
    f_lin = np.einsum("nij,nj->ni", lin, creepage)
    limit = friction * np.clip(normal_force, 0.0, None)
    resultant = np.hypot(f_lin[:, 0], f_lin[:, 1])
    safe_limit = np.where(limit > 0.0, limit, 1.0)
    u = resultant / safe_limit
    eps = np.where(u <= 3.0, 1.0 - u / 3.0 + u**2 / 27.0, 1.0 / np.maximum(u, 3.0))
    deps_du = np.where(u <= 3.0, -1.0 / 3.0 + 2.0 * u / 27.0, -1.0 / np.maximum(u, 3.0) ** 2)
    safe_res = np.where(resultant > 0.0, resultant, 1.0)
    dres = (f_lin[:, 0, None] * lin[:, 0, :] + f_lin[:, 1, None] * lin[:, 1, :]) / safe_res[
        :, None
    ]
    dres[resultant == 0.0] = 0.0
    jac = eps[:, None, None] * lin + np.einsum(
        "ni,nj->nij", f_lin, (deps_du / safe_limit)[:, None] * dres
    )
    on = limit > 0.0
    forces = np.where(on[:, None], eps[:, None] * f_lin, 0.0)
    jac = np.where(on[:, None, None], jac, 0.0)
    if coefficient_rates is None:
        return forces, jac
    r11, r22, r23, r33 = coefficient_rates.T
    xi_x, xi_y, spin = creepage.T
    lin_rate = np.column_stack([-r11 * xi_x, -r22 * xi_y - r23 * spin, r23 * xi_y - r33 * spin])
    res_rate = (f_lin[:, 0] * lin_rate[:, 0] + f_lin[:, 1] * lin_rate[:, 1]) / safe_res
    res_rate[resultant == 0.0] = 0.0
    safe_n = np.where(on, normal_force, 1.0)
    u_rate = res_rate / safe_limit - u / safe_n
    normal_rate = eps[:, None] * lin_rate + f_lin * (deps_du * u_rate)[:, None]
    return forces, jac, np.where(on[:, None], normal_rate, 0.0)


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

    def coefficients(self, normal_force: ArrayLike) -> NDArray:
        """Kalker's f11, f22, f23, f33 at normal forces N [N], shape (n, 4)."""
        a, b = hertz_semi_axes(
            normal_force,
            0.5 / self.wheel_radius,
            0.5 / self.rail_crown_radius,
            self.young_modulus,
            self.poisson_ratio,
        )
        ratio = np.divide(a, b, out=np.ones_like(a), where=b > 0)
        cij = kalker_coefficients(ratio, self.poisson_ratio)
        ab = a * b
        g = self.shear_modulus * self.scale
        return np.column_stack(
            [g * ab * cij[:, 0], g * ab * cij[:, 1], g * ab**1.5 * cij[:, 2], g * ab**2 * cij[:, 3]]
        )

    def forces(self, creepage: NDArray, normal_force: NDArray) -> tuple[NDArray, ...]:
        """Saturated (Fx, Fy, Mz), their creepage Jacobian (n, 3, 3) and their derivative with
        respect to the normal force (n, 3); see :func:`shen_hedrick_elkins`.

        The ellipse's shape does not depend on N and its size grows as N^(1/3), so
        f11, f22 ∝ N^(2/3), f23 ∝ N and f33 ∝ N^(4/3): the rates are exact.
        """
        normal = np.asarray(normal_force, dtype=float)
        coeff = self.coefficients(normal)
        safe = np.where(normal > 0, normal, 1.0)
        rates = coeff * (np.array([2.0, 2.0, 3.0, 4.0]) / 3.0) / safe[:, None]
        return shen_hedrick_elkins(creepage, coeff, normal, self.friction, rates)
