"""Generic FMI 2.0 and 3.0 co-simulation master: systems, subsystems, schemes, accelerations,
observers.

It knows nothing of bridges or trains. Typical use::

    system = CoupledSystem(subsystems, connections, start_values)
    scheme = make_scheme("jacobi", implicit=True, acceleration=make_acceleration("iqn-ils"))
    Execution(system, scheme, [MemoryRecorder()]).run(stop_time=10.0, step_size=1e-3)
"""

from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmuSubsystem
from cosim.master.fmu3 import Fmu3Subsystem
from cosim.master.loading import fmu_subsystem
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.retry import DiscardRetry
from cosim.master.schemes import make_scheme
from cosim.master.system import ConnectionSpec

__all__ = ["ConnectionSpec", "ConvergenceMeasure", "CoupledSystem", "DiagnosticsRecorder",
           "DiscardRetry", "Execution", "Fmu3Subsystem", "FmuSubsystem", "MemoryRecorder",
           "fmu_subsystem", "make_acceleration", "make_scheme"]
