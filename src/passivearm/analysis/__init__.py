"""Analysis of runs: metrics, singularity maps, sweeps, operation counts."""

from .metrics import StepMetrics, TrackingMetrics, max_deviation, step_metrics, tracking_metrics
from .sweeps import Repeatability, repeatability

__all__ = ["Repeatability", "repeatability", "StepMetrics", "TrackingMetrics", "max_deviation", "step_metrics", "tracking_metrics"]

from .singularity import (  # noqa: E402
    JointSingularityMap,
    SingularityMap,
    direct_form_multiplications,
    eq14_multiplications,
    joint_singularity_map,
    literal_eq14_multiplications,
    singularity_map,
    two_link_measure,
)

__all__ += ["JointSingularityMap", "joint_singularity_map", "SingularityMap", "direct_form_multiplications", "eq14_multiplications", "literal_eq14_multiplications",
            "singularity_map", "two_link_measure"]

from .robustness import RobustnessRow, robustness_figure, robustness_sweep, write_robustness_csv  # noqa: E402

__all__ += ["RobustnessRow", "robustness_figure", "robustness_sweep", "write_robustness_csv"]
