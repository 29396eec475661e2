"""Figures: time responses, step figures, stick diagrams."""

from .plots import plot_response, save, step_figure, stick_diagram

__all__ = ["plot_response", "save", "step_figure", "stick_diagram"]
