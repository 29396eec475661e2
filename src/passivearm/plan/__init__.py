"""Plans and references: inverse kinematics, references, point-to-point plans."""

from .ik import ELBOWS, inverse_kinematics
from .ptp import PTPPeriod, PTPPlan, goal_from_tip, plan_ptp, ptp_errors, wrap_goal
from .references import Quintic, Ramp, Step, Triangle, VelocityRamp

__all__ = [
    "PTPPeriod", "PTPPlan", "goal_from_tip", "plan_ptp", "ptp_errors", "wrap_goal","ELBOWS", "Quintic", "Ramp", "Step", "Triangle", "VelocityRamp", "inverse_kinematics"]
