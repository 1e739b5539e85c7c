"""The wheel–rail contact interface between vehicle and bridge FMUs.

- :mod:`cosim.interface.variables`: the canonical variable list (names, causality, type,
  unit) of vehicle and bridge FMUs, as specified in ``docs/interface.md``.
- :mod:`cosim.interface.checking`: checks an FMU's modelDescription against it and reports
  every problem in one :class:`cosim.errors.ConfigurationError`.
- :mod:`cosim.interface.mapping`: mapping files from interface names to a third-party FMU's
  names with unit scale factors and offsets.
- :mod:`cosim.interface.connected_fmu`: an FMU addressed by interface names through a mapping.
- :mod:`cosim.interface.mapped_connections`: the master's connections rewritten through a
  mapping (FMU names, unit conversion folded into the connection scale and offset).
"""

from cosim.interface.checking import check_fmu, check_model_description, interface_problems
from cosim.interface.mapping import InterfaceMapping, VariableMap
from cosim.interface.variables import (
    WHEELS_PER_VEHICLE,
    InterfaceVariable,
    bridge_variables,
    contact_name,
    vehicle_monitors,
    vehicle_parameters,
    vehicle_variables,
    wheel_name,
)

__all__ = [
    "WHEELS_PER_VEHICLE",
    "InterfaceMapping",
    "InterfaceVariable",
    "VariableMap",
    "bridge_variables",
    "check_fmu",
    "check_model_description",
    "contact_name",
    "interface_problems",
    "vehicle_monitors",
    "vehicle_parameters",
    "vehicle_variables",
    "wheel_name",
]
