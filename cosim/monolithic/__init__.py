"""Monolithic reference solver: the bridge and every vehicle in one implicit step, with the
wheel–rail contact enforced exactly (``docs/monolithic.md``)."""

from cosim.monolithic.state import MonolithicOutputs, MonolithicState, VehicleOutputs
from cosim.monolithic.system import MonolithicSystem

__all__ = ["MonolithicOutputs", "MonolithicState", "MonolithicSystem", "VehicleOutputs"]
