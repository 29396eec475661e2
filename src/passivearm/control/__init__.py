"""Controllers: gains, the operational-space law with PID, brake-locked control, replay."""

from .controllers import BrakeLockedController, OperationalController, PIDState, TorqueSequence
from .gains import Gains, pole_placement_gains, triple_pole_gains

__all__ = [
    "BrakeLockedController",
    "Gains",
    "OperationalController",
    "PIDState",
    "TorqueSequence",
    "pole_placement_gains",
    "triple_pole_gains",
]
