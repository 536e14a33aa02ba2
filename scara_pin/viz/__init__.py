"""Seeing the tracking: meshcat live view and playback page, and the paper-style figures."""

from .figures import (
    comparison_figure,
    plant_label,
    plot_comparison,
    plot_distributions,
    plot_result,
    result_figure,
    switching_band_center,
)
from .meshcat_scene import TrackingScene, export_html, legend_html, robot_for_result, tool_frame
from .server import LocalServer, ServerError

__all__ = [
    "LocalServer",
    "ServerError",
    "TrackingScene",
    "comparison_figure",
    "export_html",
    "legend_html",
    "plant_label",
    "plot_comparison",
    "plot_distributions",
    "plot_result",
    "result_figure",
    "robot_for_result",
    "switching_band_center",
    "tool_frame",
]
