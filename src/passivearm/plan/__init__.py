"""Plans and references: inverse kinematics, references, point-to-point plans."""

from .ik import ELBOWS, inverse_kinematics
from .references import Quintic, Ramp, Step, Triangle

__all__ = ["ELBOWS", "Quintic", "Ramp", "Step", "Triangle", "inverse_kinematics"]
