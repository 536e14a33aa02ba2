"""Seeing the tracking: meshcat live view and playback page, and the paper-style figures."""

from .figures import plot_comparison, plot_distributions, plot_result, result_figure
from .meshcat_scene import TrackingScene, export_html, robot_for_result, tool_frame
from .server import LocalServer, ServerError

__all__ = [
    "LocalServer",
    "ServerError",
    "TrackingScene",
    "export_html",
    "plot_comparison",
    "plot_distributions",
    "plot_result",
    "result_figure",
    "robot_for_result",
    "tool_frame",
]
