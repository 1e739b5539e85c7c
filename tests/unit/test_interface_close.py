"""InterfaceFMU.close frees the instance even when fmi2Terminate fails, except after
fmi2Fatal (FMI 2.0, section 2.1.3: after fmi2Error only fmi2FreeInstance is allowed, after
fmi2Fatal nothing). The C vehicle FMU's fmi2Terminate is replaced by one that fails."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException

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
