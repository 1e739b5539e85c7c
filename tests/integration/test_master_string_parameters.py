"""String parameters reach an FMU through the master (the bridge FMU's ``integrator``)."""

from __future__ import annotations

import numpy as np
import pytest
from fmu_support import bridge_fmu

from cosim.errors import ConfigurationError, CosimError
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmuSubsystem
from cosim.master.observers import MemoryRecorder
from cosim.master.schemes import make_scheme

H, STEPS = 0.01, 5


def _deck_history(start: dict) -> np.ndarray:
    system = CoupledSystem([FmuSubsystem(bridge_fmu(4), "bridge")], [],
                           {"bridge": {"ground.a_east": 1.0, **start}})
    recorder = MemoryRecorder()
    Execution(system, make_scheme("jacobi"), [recorder]).run(STEPS * H, H)
    return recorder.values("bridge.deck_mid.ur")


def test_string_parameter_selects_the_integrator():
    """A one-mode modal bridge answers a ground-acceleration step differently from the full
    model: if the String start value were dropped, both runs would use the default full
    integrator and agree to the last bit."""
    full = _deck_history({"integrator": "full"})
    modal = _deck_history({"integrator": "modal", "n_modes": 1})
    assert np.max(np.abs(full)) > 0
    assert np.max(np.abs(full - modal)) > 1e-3 * np.max(np.abs(full))


def test_string_parameter_with_a_number_is_refused():
    with pytest.raises(ConfigurationError, match="needs a string"):
        CoupledSystem([FmuSubsystem(bridge_fmu(4), "bridge")], [], {"bridge": {"integrator": 3}})


def test_unknown_integrator_name_fails_the_run():
    with pytest.raises(CosimError):
        _deck_history({"integrator": "bogus"})
