"""Controllers: gains, the operational-space law with PID, brake-locked control, replay."""

import lazy_loader

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "adaptive": ["AdaptiveController", "PayloadEstimator", "estimate_history", "payload_regressor"],
        "controllers": ["BrakeLockedController", "OperationalController", "PIDState", "TorqueSequence"],
        "gains": ["Gains", "pole_placement_gains", "triple_pole_gains"],
        "switching": ["Segment", "SequenceController", "SwitchingController"],
    },
)
