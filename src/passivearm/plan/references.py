"""References live in :mod:`passivearm.references` (below the controllers that follow them);
re-exported here for plans."""

from ..references import Quintic, Ramp, RotationQuintic, Step, TaskReference, Triangle, VelocityRamp

__all__ = ["Quintic", "Ramp", "RotationQuintic", "Step", "TaskReference", "Triangle", "VelocityRamp"]
