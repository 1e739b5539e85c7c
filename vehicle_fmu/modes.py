"""Natural frequencies and mode names of the vehicle linearised on rigid straight track.

The car body and the two bogies (18 DOF) vibrate on their suspensions while the wheelsets are
held by the rails: rigid normal contact fixes their vertical motion and roll, and at running
speed the creep forces (damping coefficients f/v of order 1e5–1e6 N·s/m per wheel) hold them
laterally, longitudinally and in yaw. The undamped problem K·φ = ω²·M·φ uses the suspension
stiffness with the geometric stiffness of the static preloads (the supported weight's
overturning moment), as assembled by :mod:`vehicle_fmu.suspension`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.frames import TrajectoryFrames
from vehicle_fmu.layout import SLOT_NAMES, vehicle_layout
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.suspension import suspension_forces

__all__ = ["Mode", "running_eigenvalues", "suspension_modes"]

_CAR_NAMES = {
    "x": "car-body longitudinal",
    "y": "car-body lateral (lower sway)",
    "z": "car-body bounce",
    "roll": "car-body roll (upper sway)",
    "pitch": "car-body pitch",
    "yaw": "car-body yaw",
}
_BOGIE_WORDS = {"x": "longitudinal", "y": "lateral", "z": "bounce", "roll": "roll",
                "pitch": "pitch", "yaw": "yaw"}


@dataclass(frozen=True)
class Mode:
    """One natural mode.

    Attributes
    ----------
    name
        Descriptive name (e.g. ``"car-body bounce"``, ``"bogie pitch (anti-phase)"``).
    frequency_hz
        Undamped natural frequency [Hz].
    shape
        Mass-normalised mode shape over the 18 body coordinates (car, bogie 1, bogie 2; slots
        x, y, z, roll, pitch, yaw each), shape (18,).
    energy
        Fraction of the modal kinetic energy in each of those coordinates, shape (18,).
    """

    name: str
    frequency_hz: float
    shape: NDArray
    energy: NDArray


def _name(energy: NDArray, shape: NDArray) -> str:
    per_body = energy.reshape(3, 6)
    if per_body[0].sum() >= per_body[1:].sum():
        return _CAR_NAMES[SLOT_NAMES[int(np.argmax(per_body[0]))]]
    bogies = per_body[1:].sum(axis=0)
    slot = int(np.argmax(bogies))
    a, b = shape[6 + slot], shape[12 + slot]
    phase = "in phase" if a * b > 0 else "anti-phase"
    return f"bogie {_BOGIE_WORDS[SLOT_NAMES[slot]]} ({phase})"


def suspension_modes(params: VehicleParameters, gravity: float = 9.81) -> list[Mode]:
    """The 18 suspension modes of the car body and bogies, by increasing frequency."""
    layout = vehicle_layout(params, gravity)
    nb = layout.n_bodies
    level = TrajectoryFrames(
        s=np.zeros(nb), rotation=np.repeat(np.eye(3)[None], nb, axis=0),
        origin=np.zeros((nb, 3)), omega=np.zeros((nb, 3)), omega_rate=np.zeros((nb, 3)),
        curvature=np.zeros(nb), cant=np.zeros(nb),
    )
    susp = suspension_forces(layout, level, level, level, 0.0, 1.0)
    keep = np.arange(18)
    stiffness = susp.stiffness[np.ix_(keep, keep)]
    stiffness = 0.5 * (stiffness + stiffness.T)
    mass = np.concatenate(
        [np.concatenate([[layout.mass[i]] * 3, layout.inertia[i]]) for i in range(3)]
    )
    eigval, vectors = scipy.linalg.eigh(stiffness, np.diag(mass))
    modes = []
    for lam, vec in zip(eigval, vectors.T, strict=True):
        energy = mass * vec**2
        energy = energy / energy.sum()
        freq = float(np.sqrt(max(lam, 0.0)) / (2 * np.pi))
        modes.append(Mode(_name(energy, vec), freq, vec, energy))
    return modes


def running_eigenvalues(model, state=None) -> tuple[NDArray, NDArray]:
    """Eigenvalues of the running vehicle linearised about a quasi-static state.

    The reduced (rigid-contact) coordinates of ``model`` (a
    :class:`~vehicle_fmu.model.VehicleModel`) with the creep forces linearised at the state
    (default: its :meth:`equilibrium_state`), normal forces held at their values there.

    Returns
    -------
    eigenvalues
        Of the first-order system, shape (2·n_ind,) [1/s]: a positive real part is a growing
        mode (hunting).
    vectors
        The corresponding coordinate parts mapped to the n_dof coordinates, shape
        (n_dof, 2·n_ind).
    """
    state = model.equilibrium_state() if state is None else state
    geo = model._geometry_at(state.t)
    ev = model._evaluate(state.q, state.qd, geo, RailKinematics.zeros(model.n_wheels),
                         np.zeros(3), state.normal_force, elastic=False)
    red = model.geometry.reduction
    mass = red.T @ np.diag(model.mass) @ red
    stiffness = red.T @ ev.d_dq @ red
    damping = red.T @ ev.d_dqd @ red
    n = mass.shape[0]
    system = np.block([
        [np.zeros((n, n)), np.eye(n)],
        [-np.linalg.solve(mass, stiffness), -np.linalg.solve(mass, damping)],
    ])
    eigenvalues, vectors = scipy.linalg.eig(system)
    return eigenvalues, red @ vectors[:n]
