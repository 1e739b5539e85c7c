"""The bridge FMU through FMPy: validation, the Frýba moving-force solution, rollback."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from fmu_support import bridge_fmu, simply_supported_toml

from bridge_fmu.parameters import BridgeParameters
from cosim.interface import bridge_variables, check_fmu
from cosim.interface.connected_fmu import InterfaceFMU

# Frýba beam: 20 m span, EI = 3e10 N m², 1e4 kg/m (f1 = 6.8 Hz); 1 m elements.
SPAN, EI, MU, FORCE = 20.0, 3.0e10, 1.0e4, 1.0e5
OMEGA1 = (np.pi / SPAN) ** 2 * np.sqrt(EI / MU)


@pytest.fixture(scope="module")
def beam_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("beam") / "beam.toml"
    return simply_supported_toml(path, SPAN, EI, 1.0, MU, 1.0)


def fryba_midspan(t: np.ndarray, alpha: float, speed: float, terms: int = 200) -> np.ndarray:
    """Frýba's series for the midspan deflection under a moving force (reference README §6),
    positive downwards [m]."""
    omega = np.pi * speed / SPAN
    n = np.arange(1, terms + 1)[:, None]
    series = (np.sin(n * omega * t) - (alpha / n) * np.sin(n**2 * OMEGA1 * t)) / (
        n**2 * (n**2 - alpha**2)) * np.sin(n * np.pi / 2)
    return 2 * FORCE * SPAN**3 / (np.pi**4 * EI) * series.sum(axis=0)


def test_beam_file_is_the_simply_supported_beam(beam_file):
    """The test's parameter file describes exactly BridgeParameters.simply_supported."""
    expected = BridgeParameters.simply_supported(SPAN, EI, 1.0, MU, max_element_length=1.0)
    assert BridgeParameters.from_toml(beam_file) == expected


@pytest.mark.parametrize("n_contacts", [4, 80])
def test_bridge_fmu_validates_and_conforms(n_contacts):
    """validate_fmu reports no problem; the interface check finds every variable."""
    path = bridge_fmu(n_contacts)
    assert validate_fmu(str(path)) == []
    md = check_fmu(path, "bridge")
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    names = {v.name for v in md.modelVariables}
    assert {v.name for v in bridge_variables(n_contacts)} <= names
    assert f"contact[{n_contacts + 1}].s" not in names


def _open_beam(beam_file, name="bridge", **options) -> InterfaceFMU:
    return InterfaceFMU(bridge_fmu(4), "bridge", name, parameters={
        "parameter_file": str(beam_file), "damping_ratio": 0.0, **options})


def _load(fmu: InterfaceFMU, s: float, speed: float, fz: float) -> None:
    fmu.set({"contact[1].active": True, "contact[1].track": 1, "contact[1].s": s,
             "contact[1].v": speed, "contact[1].y": 0.0, "contact[1].Fz": fz})


@pytest.mark.parametrize(("alpha", "options"), [
    (0.3, {}), (0.5, {}), (0.5, {"integrator": "modal", "n_modes": 30})])
def test_bridge_fmu_reproduces_fryba(beam_file, alpha, options):
    """A constant force crossing the undamped beam: the peak midspan deflection over the
    crossing matches Frýba's series, and so does the whole history. Also with the modal
    integrator on 30 modes (the omitted vertical modes contribute below 1/n⁴ ≈ 1e-4 of the
    first). The acceptance bound is 2 %; the 1 m mesh and h = L/(c·400) Newmark steps give
    far less. Measured: peak 0.6e-4, 1.5e-4 and 0.2e-4 low, history within 5.5e-4, 2.5e-4
    and 4.4e-4 of the peak (α = 0.3, 0.5, 0.5 modal). Asserted: peak within 1e-3, history
    within 2e-3, as in tests/reference/test_bridge_beams.py (0.3 %), so that a percent-level
    regression through the FMU (a wrong load position or time of the inputs) fails."""
    speed = alpha * OMEGA1 * SPAN / np.pi
    steps = 400
    h = SPAN / speed / steps
    fmu = _open_beam(beam_file, **options)
    try:
        mid = np.empty(steps)
        for n in range(steps):
            t1 = (n + 1) * h
            _load(fmu, speed * t1, speed, -FORCE)
            fmu.do_step(n * h, h)
            mid[n] = fmu.get(["deck_mid.uz"])["deck_mid.uz"]
    finally:
        fmu.close()
    t = np.arange(1, steps + 1) * h
    static = FORCE * SPAN**3 / (48 * EI)
    exact = fryba_midspan(t, alpha, speed)
    assert -mid.min() / static == pytest.approx(exact.max() / static, rel=1e-3)
    assert np.max(np.abs(-mid - exact)) < 2e-3 * exact.max()


def _outputs(fmu: InterfaceFMU) -> np.ndarray:
    names = [f"contact[1].{q}" for q in ("uy", "uz", "vy", "vz", "ay", "az")]
    return fmu.get_array([*names, "deck_mid.uz", "deck_mid.az"])


def test_bridge_fmu_rollback_is_bitwise(beam_file):
    """Step, save, step with input A, restore, step with A again: identical bits; the same
    through serialise/deserialise, also into a fresh instance. The state must have moved
    between save and the first A step (else the test would prove nothing)."""
    speed, h = 50.0, 2e-3
    fmu = _open_beam(beam_file)
    other = _open_beam(beam_file, "bridge_copy")
    try:
        for n in range(20):
            _load(fmu, speed * (n + 1) * h, speed, -FORCE)
            fmu.do_step(n * h, h)
        saved = fmu.save_state()
        before = _outputs(fmu)
        blob = fmu.serialize_state(saved)
        _load(fmu, speed * 21 * h, speed, -2 * FORCE)
        fmu.do_step(20 * h, h)
        first = _outputs(fmu)
        assert not np.array_equal(first, before)
        for n in range(21, 30):  # wander off before restoring
            _load(fmu, speed * (n + 1) * h, speed, 0.5 * FORCE)
            fmu.do_step(n * h, h)
        fmu.restore_state(saved)
        np.testing.assert_array_equal(_outputs(fmu), before)
        _load(fmu, speed * 21 * h, speed, -2 * FORCE)
        fmu.do_step(20 * h, h)
        np.testing.assert_array_equal(_outputs(fmu), first)
        restored = other.deserialize_state(blob)
        other.restore_state(restored)
        _load(other, speed * 21 * h, speed, -2 * FORCE)
        other.do_step(20 * h, h)
        np.testing.assert_array_equal(_outputs(other), first)
        other.free_state(restored)
        fmu.free_state(saved)
    finally:
        fmu.close()
        other.close()
