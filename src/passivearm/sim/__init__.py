"""Simulation: the digital loop, hybrid brakes, sensors and actuators, native and MuJoCo plants."""

from .cycle import Phase, whole_steps
from .drives import ARCMIN, Drive
from .friction import StickSlip
from .loop import DEFAULT_DT, simulate
from .observer import ObserverSettings, VelocityObserver
from .plant import MujocoPlant, NativePlant, PlantState, impact_velocities, make_plant, model_step
from .result import SimulationResult, read_csv
from .sensors import (
    IDEAL_ACTUATOR,
    IDEAL_SENSORS,
    OBSERVER_SENSORS,
    REALISTIC_ACTUATOR,
    REALISTIC_PASSIVE_COULOMB,
    REALISTIC_SENSORS,
    ActuatorModel,
    SensorModel,
)
from .simulated_arm import SimulatedArm
from .stops import ArmStopped, StopKind

__all__ = [
    "ARCMIN", "DEFAULT_DT", "Drive", "IDEAL_ACTUATOR", "IDEAL_SENSORS", "OBSERVER_SENSORS", "REALISTIC_ACTUATOR", "REALISTIC_PASSIVE_COULOMB",
    "REALISTIC_SENSORS", "ActuatorModel", "MujocoPlant", "NativePlant", "ObserverSettings", "Phase", "PlantState", "SensorModel",
    "SimulatedArm", "SimulationResult", "StickSlip", "ArmStopped", "StopKind", "VelocityObserver", "impact_velocities", "make_plant", "model_step", "read_csv", "simulate", "whole_steps",
]
