"""The seed's experiments as data, and the runner behind ``passivearm reproduce``."""

from .scenarios import (
    DEFAULT_LAMBDA, IDEAL, REALISTIC, START_XY, VARIANTS, ScenarioRun, Variant, seed_start, step_scenario,
    track_scenario,
)

__all__ = [
    "DEFAULT_LAMBDA", "IDEAL", "REALISTIC", "START_XY", "VARIANTS", "ScenarioRun", "Variant", "seed_start",
    "step_scenario", "track_scenario",
]
