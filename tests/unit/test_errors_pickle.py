"""Every error the project raises crosses a process boundary intact (study workers, Dask):
pickled and unpickled it has its type, message and attributes. The default pickling of an
exception calls ``__init__`` with the message alone, which these signatures refuse.

The round trips run in a fresh interpreter that imports only the errors' modules: importing
Dask's ``distributed`` (``cosim.batch``) installs tblib's picklers for every exception class
defined at that moment, which would hide the defect in this test process but not in a study
worker's parent, which does not import Dask.
"""

from __future__ import annotations

import subprocess
import sys

CHILD = r'''
import pickle, sys
from bridge_fmu.model import BridgeStepError
from cosim.errors import ConfigurationError, ConvergenceError, RecordError, SubsystemError
from cosim.master.extraction import FmuRefusedError
from cosim.master.finiteness import NonFiniteOutputError
from cosim.master.fmu import FmiCallError, StepDiscardedError
from cosim.master.fmu3 import EarlyReturnError, TerminationRequestedError
from cosim.master.rejection import StepRejectedError
from cosim.master.retry import DiscardNotRetriedError
from cosim.results.errors import RunFileError
from cosim.results.events import ContactLossEvent
from cosim.study.contact_loss import ContactLossError
from vehicle_fmu.model import VehicleStepError

assert "tblib" not in sys.modules and "distributed" not in sys.modules
errors = [
    ConfigurationError(["a: bad", "b: worse"], "scenario.toml"),
    RecordError("x.AT2", "NPTS missing", line=4),
    SubsystemError("bridge", "fmi2DoStep", 1.25, "diverged"),
    ConvergenceError(12, 0.06, 50, 3.5e-3),
    FmiCallError("vehicle_01", "fmi2DoStep", 0.5, 3, "error"),
    StepDiscardedError("vehicle_01", "fmi2DoStep", 0.5, 2),
    NonFiniteOutputError("bridge", "fmi2GetReal", 0.1, [("contact[1].uz", float("nan"))]),
    TerminationRequestedError("v", "fmi3DoStep", 0.2),
    EarlyReturnError("v", "fmi3DoStep", 0.2, "early"),
    StepRejectedError("v", "fmi2DoStep", 0.3),
    DiscardNotRetriedError(StepRejectedError("v", "fmi2DoStep", 0.3), "no rollback"),
    FmuRefusedError("a#b.fmu", "'#' in the path"),
    RunFileError("run.h5", "no /signals"),
    ContactLossError([ContactLossEvent(1, 8, 4.995, 5.6, -6579.0, True)]),
    VehicleStepError(0.75, "increment", 2.5e-6),
    BridgeStepError(0.75, "displacements"),
]
for error in errors:
    name = type(error).__name__
    try:
        back = pickle.loads(pickle.dumps(error))
    except Exception as exc:
        print(f"{name}: {type(exc).__name__}: {exc}")
        continue
    same = (type(back) is type(error) and str(back) == str(error) and back.args == error.args
            and {k: str(v) for k, v in vars(back).items()}
            == {k: str(v) for k, v in vars(error).items()})
    print(f"{name}: {'ok' if same else 'changed'}")
'''


def test_every_error_survives_pickling() -> None:
    done = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 16
    assert [line for line in lines if not line.endswith(": ok")] == []
