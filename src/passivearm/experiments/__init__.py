"""The seed's experiments as data, and the runner behind ``passivearm reproduce``."""

import lazy_loader

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "maps": ["MapRun", "map_study"],
        "move": ["MoveRun", "move_scenario"],
        "ptp": [
            "PTP_GOAL", "PTPRun", "make_arm_ptp_plan", "make_ptp_plan", "ptp_repeatability", "run_plan",
            "write_repeatability",
        ],
        "robustness": [
            "RobustnessRow", "robustness_sweep", "robustness_table", "write_robustness", "write_robustness_csv",
        ],
        "scenarios": [
            "DEFAULT_LAMBDA", "IDEAL", "OBSERVER", "REALISTIC", "START_XY", "VARIANTS", "ScenarioRun", "Variant",
            "coupling_summary", "ramp_scenario", "seed_start", "step_scenario", "track_scenario", "variant_for",
        ],
        "sweep": ["PARAMETERS", "SweepSpec", "sweep"],
    },
)
