"""Figures: time responses, step figures, stick diagrams."""

from .plots import plot_response, ptp_figure, repeatability_figure, save, step_figure, stick_diagram

__all__ = ["plot_response", "ptp_figure", "repeatability_figure", "save", "step_figure", "stick_diagram"]
