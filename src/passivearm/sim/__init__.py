"""Simulation: the digital loop, hybrid brakes, sensors and actuators, native and MuJoCo plants."""

import lazy_loader

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "cycle": ["Phase", "whole_steps"],
        "drives": ["ARCMIN", "Drive"],
        "friction": ["StickSlip"],
        "loop": ["DEFAULT_DT", "simulate"],
        "observer": ["ObserverSettings", "VelocityObserver"],
        "plant": ["MujocoPlant", "NativePlant", "PlantState", "impact_velocities", "make_plant", "model_step"],
        "result": ["SimulationResult", "read_csv"],
        "sensors": [
            "IDEAL_ACTUATOR", "IDEAL_SENSORS", "OBSERVER_SENSORS", "REALISTIC_ACTUATOR", "REALISTIC_PASSIVE_COULOMB",
            "REALISTIC_SENSORS", "ActuatorModel", "SensorModel",
        ],
        "simulated_arm": ["SimulatedArm"],
        "stops": ["ArmStopped", "StopKind"],
    },
)
