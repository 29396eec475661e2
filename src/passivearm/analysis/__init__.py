"""Analysis of runs: metrics, singularity maps, repeatability, operation counts."""

import lazy_loader

# Each name is loaded from its module on first use (SPEC 1): importing the package loads none of them.
__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "metrics": ["StepMetrics", "TrackingMetrics", "max_deviation", "step_metrics", "tracking_metrics"],
        "operations": ["direct_form_multiplications", "eq14_multiplications", "literal_eq14_multiplications"],
        "singularity": [
            "JointSingularityMap", "SingularityMap", "joint_singularity_map", "singularity_map", "two_link_measure",
        ],
        "sweeps": ["Repeatability", "repeatability"],
    },
)
