"""The bridge slave's step kept across the iterations of a macro step.

A coupled macro step restores the bridge to the state of its start and steps it again with
new forces at the same contact points. The slave keeps the model's prepared step
(:meth:`BridgeModel.prepare_step`) while the state object, the times and the point and
ground inputs are bitwise those of its last step, and runs it with the new forces; whatever
else differs makes it prepare the step anew. Either way a step must leave in the buffers
exactly what a fresh slave's one step with the same inputs leaves, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from bridge_fmu.cosim_bridge_slave import CosimBridge

H = 5e-3
N_SLOTS = 4


def _bridge(tmp_path) -> CosimBridge:
    (tmp_path / "cosim_bridge_structure.toml").write_text(f"n_contacts = {N_SLOTS}\n")
    slave = CosimBridge(instance_name="b", resources=str(tmp_path))
    slave.exit_initialization_mode()
    return slave


def _inputs(slave: CosimBridge, n: int, scale: float = 1.0) -> None:
    """Slots 1–3 on the deck near mid-span at 33 m/s, slot 4 off; forces of step n."""
    slave._active[:] = [True, True, True, False]
    slave._track[:] = 1
    s = 100.0 + 33.0 * n * H + np.array([0.0, 0.0, 2.5, 0.0])
    slave._inputs[:, 0] = s
    slave._inputs[:, 1] = 33.0
    slave._inputs[:, 2] = [-0.7175, 0.7175, -0.7175, 0.0]
    slave._inputs[:, 3] = 0.0
    slave._inputs[:, 4] = scale * 2e3 * np.cos(n + np.arange(N_SLOTS))
    slave._inputs[:, 5] = -scale * 7e4 * (1.0 + 0.1 * np.sin(n + np.arange(N_SLOTS)))
    slave._ground[:] = [0.3 * np.sin(n), 0.2 * np.cos(n), 0.1]


def _outputs(slave: CosimBridge) -> np.ndarray:
    return np.concatenate([slave._rail.ravel(), slave._monitor,
                           slave._state.u, slave._state.v, slave._state.a])


def _started(tmp_path, steps: int) -> CosimBridge:
    slave = _bridge(tmp_path)
    for n in range(steps):
        _inputs(slave, n + 1)
        assert slave.do_step(n * H, H)
    return slave


@pytest.mark.parametrize("change", ["forces", "y", "s", "ground", "active", "none"])
def test_a_repeated_step_equals_a_fresh_slaves_step(tmp_path, change):
    """Step 3 taken, the state restored, step 3 taken again with one kind of input changed:
    the result equals that of a slave that takes step 3 with the changed inputs only."""
    def changed(slave: CosimBridge) -> None:
        _inputs(slave, 3)
        if change == "forces":
            slave._inputs[:, 3:] *= 1.01
        elif change == "y":
            slave._inputs[0, 2] += 1e-3
        elif change == "s":
            slave._inputs[2, 0] += 0.01
        elif change == "ground":
            slave._ground[1] += 0.05
        elif change == "active":
            slave._active[2] = False

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    repeated = _started(tmp_path / "a", 2)
    saved = repeated._get_fmu_state()
    _inputs(repeated, 3)
    assert repeated.do_step(2 * H, H)
    repeated._set_fmu_state(saved)
    changed(repeated)
    assert repeated.do_step(2 * H, H)

    fresh = _started(tmp_path / "b", 2)
    changed(fresh)
    assert fresh.do_step(2 * H, H)
    np.testing.assert_array_equal(_outputs(repeated), _outputs(fresh))


def test_the_kept_step_is_used_only_from_the_same_state(tmp_path):
    """After a step the kept step belongs to the state it started from: the next step (a
    new state, later times) prepares its own, and a restored state finds the one kept."""
    slave = _started(tmp_path, 2)
    saved = slave._get_fmu_state()
    _inputs(slave, 3)
    assert slave.do_step(2 * H, H)
    kept = slave._kept_step[2]
    assert kept is not None
    _inputs(slave, 4)
    assert slave.do_step(3 * H, H)
    assert slave._kept_step[2] is not kept
    slave._set_fmu_state(saved)
    _inputs(slave, 3, scale=1.02)
    assert slave.do_step(2 * H, H)
    assert slave._kept_step[2] is not kept  # the step from 2H was replaced by the one from 3H
