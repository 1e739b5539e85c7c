"""Vehicle physics: 3D multibody railway vehicle with wheel–rail contact, and track geometry.

Pure numerics (numpy/scipy only); the FMI slave module wraps it. Entry points:
:class:`VehicleParameters`, :class:`VehicleModel` (``equilibrium_state``, ``wheel_points``,
``step``), the values :class:`VehicleState` and :class:`WheelForces`, and
:func:`suspension_modes`. See docs/vehicle.md.
"""

from vehicle_fmu.model import VehicleModel, VehicleStepError
from vehicle_fmu.modes import running_eigenvalues, suspension_modes
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.state import VehicleState, WheelForces

__all__ = [
    "VehicleModel",
    "VehicleParameters",
    "VehicleState",
    "VehicleStepError",
    "WheelForces",
    "running_eigenvalues",
    "suspension_modes",
]
