"""Bridge physics: 3D finite-element model of a curved continuous railway bridge.

Pure numerics (numpy/scipy only); the FMI slave module wraps it. Entry points:
:class:`BridgeParameters` (data), :class:`BridgeModel` (matrices, stepping, contact-point
kinematics, modes, monitoring), :class:`BridgeState`, :class:`RayleighDamping`.
"""

from bridge_fmu.damping import DEFAULT_DAMPING, RayleighDamping
from bridge_fmu.modal import ModalResult
from bridge_fmu.model import BridgeModel, BridgeState, BridgeStepError, RailOperator
from bridge_fmu.parameters import BridgeParameters, Material, Pier, Section, Support

__all__ = [
    "DEFAULT_DAMPING",
    "BridgeModel",
    "BridgeParameters",
    "BridgeState",
    "BridgeStepError",
    "Material",
    "ModalResult",
    "Pier",
    "RailOperator",
    "RayleighDamping",
    "Section",
    "Support",
]
