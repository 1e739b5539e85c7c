"""The curved bridge under the recorded Managua ground motion (RSN 96, E–W component)."""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.model import BridgeModel
from bridge_fmu.parameters import BridgeParameters
from cosim.ground_motion import read_at2
from vehicle_fmu.contact_data import ContactPoints


def _radial_history(model: BridgeModel, east: np.ndarray, h: float) -> np.ndarray:
    none = ContactPoints([], [], [], [], [])
    state = model.initial_state()
    out = np.empty(len(east))
    for k, a in enumerate(east):
        state, _ = model.step(state, h, none, np.zeros((0, 3)), np.array([a, 0.0, 0.0]),
                              t_end=(k + 1) * h)
        out[k] = model.midpoint_displacement(state)[1]
    return out


@pytest.mark.slow
def test_deck_rings_at_the_first_lateral_mode_after_the_strong_motion(managua_dir):
    """With the chord heading North the E–W component is radial at mid-length. After the
    strong motion (5–95 % Arias duration 8 s, over by 15 s) the midpoint rings in free
    vibration, dominated by the first lateral mode (68 % of the E–W mass): the Fourier peak
    of the radial displacement from 15 s on lies within 0.05 Hz (about twice the resolution
    of the 32 s window, zero-padded) of that mode's frequency. The modal integrator
    (50 modes) reproduces the full one to 1 % of the peak."""
    record = read_at2(managua_dir / "RSN96_MANAGUA_B-ESO090.AT2")
    params = BridgeParameters.paper()
    full = BridgeModel(params)
    h = record.dt_s
    radial = _radial_history(full, record.acceleration_mps2, h)
    modes = full.modes(3)
    f_lateral = modes.frequencies_hz[modes.first("lateral")]
    tail = radial[int(15.0 / h):]
    tail = tail - tail.mean()
    spectrum = np.abs(np.fft.rfft(tail * np.hanning(len(tail)), n=8 * len(tail)))
    freqs = np.fft.rfftfreq(8 * len(tail), h)
    assert freqs[np.argmax(spectrum)] == pytest.approx(f_lateral, abs=0.05)

    modal = BridgeModel(params, integrator="modal", n_modes=50)
    radial_modal = _radial_history(modal, record.acceleration_mps2, h)
    assert np.max(np.abs(radial_modal - radial)) < 0.01 * np.max(np.abs(radial))
