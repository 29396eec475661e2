"""The seed's experiments as data, and the runner behind ``passivearm reproduce``."""

from .maps import MapRun, map_study
from .move import MoveRun, move_scenario
from .ptp import PTP_GOAL, PTPRun, make_arm_ptp_plan, make_ptp_plan, ptp_repeatability, run_plan, write_repeatability
from .robustness import RobustnessRow, robustness_sweep, robustness_table, write_robustness, write_robustness_csv
from .scenarios import (
    DEFAULT_LAMBDA,
    IDEAL,
    OBSERVER,
    REALISTIC,
    START_XY,
    VARIANTS,
    ScenarioRun,
    Variant,
    coupling_summary,
    ramp_scenario,
    seed_start,
    step_scenario,
    track_scenario,
    variant_for,
)
from .sweep import PARAMETERS, SweepSpec, sweep

__all__ = [
    "MapRun", "map_study", "MoveRun", "PTP_GOAL", "PTPRun", "RobustnessRow", "move_scenario", "robustness_sweep", "robustness_table", "write_robustness", "write_robustness_csv", "make_arm_ptp_plan", "make_ptp_plan", "ptp_repeatability", "run_plan", "write_repeatability",
    "DEFAULT_LAMBDA", "IDEAL", "OBSERVER", "REALISTIC", "START_XY", "VARIANTS", "ScenarioRun", "Variant", "ramp_scenario", "seed_start", "variant_for", "coupling_summary",
    "step_scenario", "track_scenario", "PARAMETERS", "SweepSpec", "sweep",
]
