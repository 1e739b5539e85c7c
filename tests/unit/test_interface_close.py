"""InterfaceFMU.close frees the instance even when fmi2Terminate fails, except after
fmi2Fatal (FMI 2.0, section 2.1.3: after fmi2Error only fmi2FreeInstance is allowed, after
fmi2Fatal nothing). The C vehicle FMU's fmi2Terminate is replaced by one that fails."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from cosim.errors import SubsystemError
from cosim.fmu_build.c_vehicle import build_c_vehicle
from cosim.interface.connected_fmu import InterfaceFMU


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    return build_c_vehicle(tmp_path_factory.mktemp("close") / "vehicle_c.fmu")


def _failing_terminate(fmu: InterfaceFMU, status: int) -> list[str]:
    """Make fmi2Terminate return ``status``; return the list the FMI calls made go to."""
    calls: list[str] = []
    slave = fmu._slave
    free = slave.freeInstance

    def terminate() -> None:
        calls.append("fmi2Terminate")
        raise FMICallException("fmi2Terminate", status)

    def free_instance() -> None:
        calls.append("fmi2FreeInstance")
        free()

    slave.terminate, slave.freeInstance = terminate, free_instance
    return calls


def test_close_frees_the_instance_when_terminate_returns_error(vehicle):
    """fmi2Terminate returns fmi2Error: close raises the SubsystemError naming it, after
    fmi2FreeInstance (which unloads the library) and the unzip folder's removal; a second
    close calls nothing."""
    fmu = InterfaceFMU(vehicle, "vehicle", "veh_error")
    calls = _failing_terminate(fmu, 3)
    with pytest.raises(SubsystemError, match="veh_error: fmi2Terminate failed"):
        fmu.close()
    assert calls == ["fmi2Terminate", "fmi2FreeInstance"]
    assert not Path(fmu._unzip_dir).exists()
    fmu.close()
    assert calls == ["fmi2Terminate", "fmi2FreeInstance"]


def test_close_abandons_the_instance_when_terminate_returns_fatal(vehicle):
    """fmi2Terminate returns fmi2Fatal: no further FMI call, not even fmi2FreeInstance."""
    fmu = InterfaceFMU(vehicle, "vehicle", "veh_fatal")
    calls = _failing_terminate(fmu, 4)
    with pytest.raises(SubsystemError, match="veh_fatal: fmi2Terminate failed"):
        fmu.close()
    assert calls == ["fmi2Terminate"]
    fmu.close()
    assert calls == ["fmi2Terminate"]


def test_close_after_an_error_only_frees_the_instance(vehicle):
    """A step returned fmi2Error: close calls fmi2FreeInstance and not fmi2Terminate."""
    fmu = InterfaceFMU(vehicle, "vehicle", "veh_step_error")
    calls = _failing_terminate(fmu, 3)

    def do_step(**_) -> None:
        raise FMICallException("fmi2DoStep", 3)

    fmu._slave.doStep = do_step
    with pytest.raises(SubsystemError, match="veh_step_error: fmi2DoStep failed"):
        fmu.do_step(0.0, 0.001)
    fmu.close()
    assert calls == ["fmi2FreeInstance"]


def test_a_failed_instantiation_unloads_the_library(vehicle, monkeypatch):
    """fmi2Instantiate fails (FMPy raises): the constructor raises the SubsystemError naming
    it, and the library FMU2Slave loaded is unloaded once."""
    freed = []
    free_library = FMU2Slave.freeLibrary

    def instantiate(self, **_) -> None:
        raise Exception("Failed to instantiate model")

    def counted_free_library(self) -> None:
        freed.append(self.instanceName)
        free_library(self)

    monkeypatch.setattr(FMU2Slave, "instantiate", instantiate)
    monkeypatch.setattr(FMU2Slave, "freeLibrary", counted_free_library)
    with pytest.raises(SubsystemError, match="veh_refused: fmi2Instantiate failed"):
        InterfaceFMU(vehicle, "vehicle", "veh_refused")
    assert freed == ["veh_refused"]
