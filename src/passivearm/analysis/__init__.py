"""Analysis of runs: metrics, singularity maps, sweeps, operation counts."""

from .metrics import StepMetrics, TrackingMetrics, max_deviation, step_metrics, tracking_metrics

__all__ = ["StepMetrics", "TrackingMetrics", "max_deviation", "step_metrics", "tracking_metrics"]
