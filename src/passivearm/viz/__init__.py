"""Figures: time responses, step figures, stick diagrams."""

from .plots import (operation_count_figure, plot_response, ptp_figure, repeatability_figure, save, singularity_figure,
                    step_figure, stick_diagram)

__all__ = ["operation_count_figure", "plot_response", "ptp_figure", "repeatability_figure", "save", "singularity_figure",
           "step_figure", "stick_diagram"]
