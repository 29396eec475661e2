"""Plans and references: inverse kinematics, references, point-to-point plans."""

import lazy_loader

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "ik": ["ELBOWS", "inverse_kinematics"],
        "optimal": ["JointTrajectory", "OptimalSearch", "optimal_motion", "plan_optimal_ptp"],
        "planners": ["PLANNERS", "plan_ptp"],
        "ptp": ["PTPPeriod", "PTPPlan", "goal_from_tip", "plan_periods", "ptp_errors", "wrap_goal"],
        "references": ["Quintic", "Ramp", "RotationQuintic", "Step", "TaskReference", "Triangle", "VelocityRamp"],
        "switch_planner": ["SwitchPlan", "plan_switching"],
    },
)
