"""Figures: time responses, step figures, stick diagrams, n-joint runs, the arm in 3D.

Nothing here chooses a matplotlib backend: that is the user's (the command line picks Agg).
"""

import lazy_loader

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "plots": [
            "animate", "arm_figure", "hardware_figure", "joint_singularity_figure", "operation_count_figure",
            "plot_response", "ptp_figure", "repeatability_figure", "robustness_figure", "run_figure", "save",
            "singularity_figure", "step_figure", "stick_diagram", "sweep_figure",
        ],
        "switching_adaptive": ["adaptive_figure", "switching_figure"],
    },
)
