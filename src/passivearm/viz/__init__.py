"""Figures: time responses, step figures, stick diagrams, n-joint runs, the arm in 3D.

Nothing here chooses a matplotlib backend: that is the user's (the command line picks Agg).
"""

from .plots import (
    animate,
    arm_figure,
    hardware_figure,
    joint_singularity_figure,
    operation_count_figure,
    plot_response,
    ptp_figure,
    repeatability_figure,
    robustness_figure,
    run_figure,
    save,
    singularity_figure,
    step_figure,
    stick_diagram,
    sweep_figure,
)
from .switching_adaptive import adaptive_figure, switching_figure

__all__ = [
    "adaptive_figure", "animate", "arm_figure", "hardware_figure", "joint_singularity_figure", "operation_count_figure", "plot_response",
    "ptp_figure", "repeatability_figure", "robustness_figure", "run_figure", "save", "singularity_figure", "step_figure", "stick_diagram",
    "sweep_figure", "switching_figure",
]
