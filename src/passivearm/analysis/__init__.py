"""Analysis of runs: metrics, singularity maps, sweeps, operation counts."""

from .sweeps import Repeatability, repeatability
from .metrics import StepMetrics, TrackingMetrics, max_deviation, step_metrics, tracking_metrics

__all__ = ["Repeatability", "repeatability", "StepMetrics", "TrackingMetrics", "max_deviation", "step_metrics", "tracking_metrics"]
