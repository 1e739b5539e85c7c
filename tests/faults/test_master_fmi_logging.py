"""FMI log messages reach the instance that sent them, after other instances were freed.

FMPy's native logger proxy keeps one logger per process. If each instance registered its own
callback, freeing the instance registered last would leave the proxy pointing at a freed
callback, and the next message of any other FMU would crash the process.
"""

from __future__ import annotations

import gc

import numpy as np
import pytest

from cosim.master.fmu import FmuSubsystem, StepDiscardedError
from cosim.master.subsystem import IOBinding
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.variables import VariableType


def _started(fmu, name: str, start: dict) -> FmuSubsystem:
    sub = FmuSubsystem(fmu, name)
    inputs = IOBinding.empty()
    inputs.names[VariableType.REAL] = ["u"]
    inputs.values[VariableType.REAL] = np.zeros(1)
    sub.bind(inputs, IOBinding.empty())
    sub.setup(0.0, None, start)
    sub.initialize()
    return sub


def test_message_after_another_instance_was_freed_goes_to_its_sender():
    fmu = build_mass_spring_fmu()
    failing = _started(fmu, "failing", {"fail_time": 0.05, "fail_status": 2})
    other = _started(fmu, "other", {})
    other.terminate()
    del other
    gc.collect()
    failing.set_inputs()
    with pytest.raises(StepDiscardedError) as err:
        for n in range(10):
            failing.do_step(n * 0.01, 0.01)
    assert err.value.instance == "failing"
    assert "injected failure in the step from t = 0.05" in str(err.value), (
        "the FMU's own log message was not routed to it")
    failing.terminate()
