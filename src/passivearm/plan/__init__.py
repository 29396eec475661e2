"""Plans and references: inverse kinematics, references, point-to-point plans."""

from .ik import ELBOWS, inverse_kinematics

__all__ = ["ELBOWS", "inverse_kinematics"]
