"""The paper bridge alone under the earthquake, with and without the EC8 traffic mass.

Separates the two things case (ii) and case (iii) of the study differ in: (ii) carries the
0.3·Qk traffic mass, (iii) the vehicles. Steps the bridge model (modal integrator, the
study's default damping) 2741 times by 5 ms under the record with no contact point, as the
study's case (ii) does (with the mass it reproduces case (ii)'s peaks), and prints the
deck-midpoint radial and vertical peaks [mm] and the radial spectrum's peak [Hz]; then the
peak displacement of a damped oscillator under the E–W component at the lateral mode's
frequency of each bridge (1.572 Hz bare, 1.476 Hz with the mass; damping ratios from the
Rayleigh damping at those frequencies). `docs/study-results.md` quotes the output.

    .venv/bin/python examples/bridge_alone.py

The Managua records RSN 96 (the aftershock) and RSN 95 (the mainshock) are read from the
shared ground motions when they are there (``cosim.paths.ground_motion_dir``); the synthetic
default always runs.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lsim

from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from cosim.ground_motion import GroundMotion
from cosim.ground_motion.synthetic import default_motion
from cosim.paths import ground_motion_dir
from vehicle_fmu.contact_data import ContactPoints

STEP_S, STEPS = 0.005, 2741
LATERAL_MODES_HZ = {"bare": 1.572, "EC8 mass": 1.476}
"""Lateral mode frequency [Hz] of each bridge (`cosim modes`)."""
RAYLEIGH = (0.02, 1.5, 10.0)
"""The bridge's default damping: ratio 2 % at 1.5 and 10 Hz (``docs/bridge.md``)."""


def rayleigh_ratio(f_hz: float) -> float:
    """Damping ratio of the Rayleigh damping :data:`RAYLEIGH` at ``f_hz`` [Hz]."""
    zeta, f1, f2 = RAYLEIGH
    w1, w2, w = 2 * np.pi * f1, 2 * np.pi * f2, 2 * np.pi * f_hz
    alpha, beta = 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)
    return alpha / (2 * w) + beta * w / 2


def midpoint_peaks(motion: GroundMotion, traffic_mass: bool) -> tuple[float, float, float]:
    """Radial and vertical midpoint peaks [m] and the radial spectrum's peak [Hz]."""
    model = BridgeModel(BridgeParameters.paper(), integrator="modal",
                        ec8_traffic_mass=traffic_mass)
    none = np.zeros(0)
    points = ContactPoints(np.zeros(0, int), none, none, none, np.zeros(0, bool))
    forces = np.zeros((0, 3))
    state = model.initial_state()
    radial, vertical = np.empty(STEPS), np.empty(STEPS)
    for k in range(1, STEPS + 1):
        t = k * STEP_S
        state, _ = model.step(state, STEP_S, points, forces, motion.acceleration(t), t_end=t)
        vertical[k - 1], radial[k - 1] = model.midpoint_displacement(state)
    freqs = np.fft.rfftfreq(4 * STEPS, STEP_S)
    spectrum = np.abs(np.fft.rfft(radial - radial.mean(), 4 * STEPS))
    return float(np.abs(radial).max()), float(np.abs(vertical).max()), float(
        freqs[np.argmax(spectrum)])


def oscillator_peak(acc: np.ndarray, dt_s: float, f_hz: float, zeta: float) -> float:
    """Peak relative displacement [m] of a damped oscillator under ground acceleration."""
    w = 2 * np.pi * f_hz
    system = (np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]), np.array([[0.0], [-1.0]]),
              np.array([[1.0, 0.0]]), np.array([[0.0]]))
    _, y, _ = lsim(system, acc, np.arange(acc.size) * dt_s)
    return float(np.abs(y).max())


def main() -> None:
    motions = {}
    folder = ground_motion_dir()
    for label in ("RSN 96", "RSN 95"):  # the aftershock, then the mainshock
        files = sorted(folder.glob(f"{label.replace(' ', '')}_*.AT2")) if folder else []
        if files:
            motions[label] = GroundMotion.from_files(files)
    motions["synthetic"] = default_motion()
    for name, motion in motions.items():
        for mass in (True, False):
            radial, vertical, peak_hz = midpoint_peaks(motion, mass)
            print(f"{name}, {'EC8 mass' if mass else 'bare'}: radial {radial * 1e3:.2f} mm, "
                  f"vertical {vertical * 1e3:.2f} mm, radial spectrum peak {peak_hz:.3f} Hz")
        east = np.asarray(motion.acceleration_enu)[:, 0]
        sd = {label: oscillator_peak(east, motion.dt_s, f, rayleigh_ratio(f))
              for label, f in LATERAL_MODES_HZ.items()}
        print(f"{name}, E-W oscillator: Sd(1.572 Hz) {sd['bare'] * 1e3:.1f} mm, "
              f"Sd(1.476 Hz) {sd['EC8 mass'] * 1e3:.1f} mm, ratio "
              f"{sd['bare'] / sd['EC8 mass']:.3f}")


if __name__ == "__main__":
    main()
