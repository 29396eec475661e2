"""Figures: time responses, step figures, stick diagrams."""

from .beyond import adaptive_figure, switching_figure
from .plots import (animate, joint_singularity_figure, operation_count_figure, plot_response, ptp_figure, repeatability_figure, save, singularity_figure,
                    step_figure, stick_diagram)

__all__ = ["adaptive_figure", "animate", "switching_figure", "joint_singularity_figure", "operation_count_figure", "plot_response", "ptp_figure", "repeatability_figure", "save", "singularity_figure",
           "step_figure", "stick_diagram"]
