"""A (nearly) parked train: monolithic and co-simulated static deflection agree to 1e-6.

The vehicle model needs rolling wheels (its creepages are relative to the running speed), so
"parked" is a crawl at 2 m/s (the slowest at which the vehicle step converges from the
sudden loading of the undeformed deck at this step): over the 1.5 s simulated the train moves
3 m, slowly against the bridge's first periods (0.6 s), and with the bridge damped critically
(Rayleigh ζ = 1 at 1.5 and 10 Hz, free vibration decayed by e^(−2π·1.5·1.5) ≈ 7e-7) the
response is quasi-static. Macro step 25 ms for both solvers, implicit Gauss–Seidel converged
to 1e-10.
"""

from __future__ import annotations

import numpy as np

from cosim.monolithic.comparison import cosimulate, implicit_gauss_seidel, simulate_monolithic
from cosim.monolithic.train_setup import TrainOnBridge

H, STEPS = 0.025, 60


def test_parked_train_static_deflection_equal():
    """Two vehicles straddling midspan (fronts 128 m and 103 m past the bridge start):

    - the midspan deflection of the co-simulation equals the monolithic one to 1e-6
      relative (the issue's bound; both solve the same discrete equations to 1e-10);
    - independent check that it is the static deflection: the bridge state equals
      K⁻¹·F under the final wheel forces to 2 % of its peak (what remains is the slow
      crawl's quasi-static lag), and the deck sags under the train (vertical < −0.5 mm)."""
    case = TrainOnBridge(s_front0=128.0, speed_mps=2.0, damping_ratio=1.0)
    system = case.monolithic()
    mono = simulate_monolithic(system, H, STEPS)
    cosim = cosimulate(case, implicit_gauss_seidel(1e-10), H, STEPS)
    assert mono.mid_vertical[-1] < -5e-4
    for name in ("mid_vertical", "mid_radial"):
        a, b = getattr(cosim, name)[-1], getattr(mono, name)[-1]
        assert abs(a - b) <= 1e-6 * abs(b), (name, a, b)

    state = system.initial_state()
    for _ in range(STEPS):
        state, out = system.step(state, H)
    points = system.contacts.at(state.t).points
    on = points.active
    bridge_points = type(points)(points.track, np.where(on, points.s, 0.0), points.v,
                                 points.y, on)
    forces = np.concatenate([v.forces.force for v in out.vehicles])
    static = system.bridge.static_displacement(bridge_points,
                                               np.where(on[:, None], forces, 0.0))
    assert np.max(np.abs(state.bridge.u - static)) <= 2e-2 * np.max(np.abs(static))
