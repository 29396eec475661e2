"""Analysis of runs: metrics, singularity maps, repeatability, operation counts."""

from .metrics import StepMetrics, TrackingMetrics, max_deviation, step_metrics, tracking_metrics
from .operations import direct_form_multiplications, eq14_multiplications, literal_eq14_multiplications
from .singularity import JointSingularityMap, SingularityMap, joint_singularity_map, singularity_map, two_link_measure
from .sweeps import Repeatability, repeatability

__all__ = [
    "JointSingularityMap", "Repeatability", "SingularityMap", "StepMetrics", "TrackingMetrics",
    "direct_form_multiplications", "eq14_multiplications", "joint_singularity_map", "literal_eq14_multiplications",
    "max_deviation", "repeatability", "singularity_map", "step_metrics", "tracking_metrics", "two_link_measure",
]
