"""Small coupled systems with known solutions, for tests, examples and the benchmark.

Two-mass oscillator (preCICE tutorial): m1 = m2 = 1 kg, wall springs k1 = k3 = 4π² N/m,
middle spring k12 = 16π² N/m, u1(0) = 1 m, u2(0) = 0, at rest; exact
u1,2(t) = ½cos(2πt) ± ½cos(6πt). Split at the middle spring: each half holds its mass, its wall
spring and the middle spring, receives the other displacement and returns its own.

Stiff split: a light mass (1 kg on a 1 N/m wall spring) pressed by a penalty spring k_p against
a heavy one (100 kg on a 100 N/m wall spring: the same natural frequency, 1 rad/s), as a wheel
on a structure. The penalty spring is held in the heavy body's subsystem, which receives x1 and
returns the spring force on mass 1 (force–displacement coupling).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.master.coupling import CoupledSystem
from cosim.master.fmu import FmuSubsystem
from cosim.master.mock import LinearMockSubsystem
from cosim.master.system import ConnectionSpec

K_WALL = 4.0 * np.pi**2
K_MIDDLE = 16.0 * np.pi**2


def oscillator_exact(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact displacements (u1, u2) [m] of the two-mass oscillator at times ``t`` [s]."""
    a, b = 0.5 * np.cos(2 * np.pi * t), 0.5 * np.cos(6 * np.pi * t)
    return a + b, a - b


def _half(name: str, x0: float) -> LinearMockSubsystem:
    A = [[0.0, 1.0], [-(K_WALL + K_MIDDLE), 0.0]]
    return LinearMockSubsystem(name, A, [[0.0], [K_MIDDLE]], [[1.0, 0.0]], [[0.0]], [x0, 0.0],
                               ["u"], ["x"])


OSCILLATOR_CONNECTIONS = (ConnectionSpec("left", "x", "right", "u"),
                          ConnectionSpec("right", "x", "left", "u"))


def oscillator_mocks() -> CoupledSystem:
    """The split oscillator as two exactly integrated in-process LTI subsystems."""
    return CoupledSystem([_half("left", 1.0), _half("right", 0.0)], OSCILLATOR_CONNECTIONS)


def oscillator_fmus(fmu: Path, n_substeps: int = 20) -> CoupledSystem:
    """The split oscillator as two mass–spring C FMUs (classical Runge–Kutta sub-steps)."""
    common = {"m": 1.0, "k_wall": K_WALL, "k_couple": K_MIDDLE, "method": 0,
              "n_substeps": n_substeps}
    return CoupledSystem([FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right")],
                         OSCILLATOR_CONNECTIONS,
                         {"left": {**common, "x0": 1.0}, "right": {**common, "x0": 0.0}})


STIFF_CONNECTIONS = (ConnectionSpec("mass", "x", "penalty", "u"),
                     ConnectionSpec("penalty", "f_out", "mass", "f_in"))


STIFF_MASSES = (1.0, 100.0)
"""Masses [kg] of the light and the heavy body of the stiff split."""
STIFF_WALLS = (1.0, 100.0)
"""Wall springs [N/m] of the light and the heavy body."""


def stiff_split_fmus(fmu: Path, k_penalty: float, x0: tuple[float, float] = (1.0, 0.0),
                     backward_euler: bool = True) -> CoupledSystem:
    """The stiff split as two mass–spring C FMUs (backward Euler by default)."""
    method = 1 if backward_euler else 0
    (m1, m2), (k1, k2) = STIFF_MASSES, STIFF_WALLS
    return CoupledSystem(
        [FmuSubsystem(fmu, "mass"), FmuSubsystem(fmu, "penalty")], STIFF_CONNECTIONS,
        {"mass": {"m": m1, "k_wall": k1, "x0": x0[0], "method": method},
         "penalty": {"m": m2, "k_wall": k2, "k_couple": k_penalty, "x0": x0[1],
                     "method": method}})


def stiff_monolithic_backward_euler(k_penalty: float, h: float, n_steps: int,
                                    x0: tuple[float, float] = (1.0, 0.0)) -> np.ndarray:
    """Monolithic backward Euler of the stiff pair; displacements, shape (n_steps + 1, 2)."""
    (k1, k2) = STIFF_WALLS
    M = np.diag(STIFF_MASSES)
    K = np.array([[k1 + k_penalty, -k_penalty], [-k_penalty, k2 + k_penalty]])
    lhs = M / h + h * K
    x, v = np.array(x0, dtype=float), np.zeros(2)
    out = [x.copy()]
    for _ in range(n_steps):
        v = np.linalg.solve(lhs, M @ v / h - K @ x)
        x = x + h * v
        out.append(x.copy())
    return np.array(out)


def failing_pair_file(folder: Path, fmu: Path | str, fail_status: int) -> Path:
    """A ``cosim simulate`` system file (``failing.toml`` in ``folder``) of two mass–spring
    test FMUs coupled by their displacements, the right one returning ``fail_status`` from
    its step at t = 0.35 s (the test FMUs' ``fail_time``/``fail_status`` parameters)."""
    path = Path(folder) / "failing.toml"
    path.write_text(f"""
name = "failing"
[[component]]
name = "left"
fmu = "{fmu}"
[component.start]
x0 = 1.0
k_couple = 2.0
[[component]]
name = "right"
fmu = "{fmu}"
[component.start]
k_couple = 2.0
fail_time = 0.35
fail_status = {int(fail_status)}
[[connection]]
from = "left.x"
to = "right.u"
[[connection]]
from = "right.x"
to = "left.u"
""")
    return path
