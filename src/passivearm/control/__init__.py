"""Controllers: gains, the operational-space law with PID, brake-locked control, replay."""

from .adaptive import AdaptiveController, PayloadEstimator, estimate_history, payload_regressor
from .controllers import BrakeLockedController, OperationalController, PIDState, TorqueSequence
from .gains import Gains, pole_placement_gains, triple_pole_gains
from .switching import Segment, SequenceController, SwitchingController

__all__ = [
    "AdaptiveController",
    "PayloadEstimator",
    "payload_regressor",
    "estimate_history",
    "BrakeLockedController",
    "Gains",
    "OperationalController",
    "PIDState",
    "Segment",
    "SequenceController",
    "SwitchingController",
    "TorqueSequence",
    "pole_placement_gains",
    "triple_pole_gains",
]
