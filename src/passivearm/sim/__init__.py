"""Simulation: the digital loop, hybrid brakes, sensors and actuators, native and MuJoCo plants."""

from .drives import ARCMIN, Drive
from .friction import StickSlip
from .loop import DEFAULT_DT, Phase, simulate, whole_steps
from .observer import ObserverSettings, VelocityObserver
from .plant import MujocoPlant, NativePlant, PlantState, impact_velocities, make_plant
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

__all__ = [
    "ARCMIN", "DEFAULT_DT", "Drive", "IDEAL_ACTUATOR", "IDEAL_SENSORS", "OBSERVER_SENSORS", "REALISTIC_ACTUATOR", "REALISTIC_PASSIVE_COULOMB",
    "REALISTIC_SENSORS", "ActuatorModel", "MujocoPlant", "NativePlant", "ObserverSettings", "Phase", "PlantState", "SensorModel",
    "SimulationResult", "StickSlip", "VelocityObserver", "impact_velocities", "make_plant", "read_csv", "simulate", "whole_steps",
]
