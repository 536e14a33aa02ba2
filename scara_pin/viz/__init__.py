"""Seeing the tracking: meshcat live view and playback page, the paper-style figures, identification's figure."""

from .figures import (
    comparison_figure,
    plant_label,
    plot_comparison,
    plot_distributions,
    plot_result,
    result_figure,
    switching_band_center,
)
from .identification import build_identification_figure, identification_figure, parameter_labels
from .meshcat_scene import TrackingScene, export_html, legend_html, robot_for_result, tool_frame
from .progress import SearchProgress
from .server import LocalServer, ServerError

__all__ = [
    "LocalServer",
    "SearchProgress",
    "ServerError",
    "TrackingScene",
    "build_identification_figure",
    "comparison_figure",
    "export_html",
    "identification_figure",
    "legend_html",
    "parameter_labels",
    "plant_label",
    "plot_comparison",
    "plot_distributions",
    "plot_result",
    "result_figure",
    "robot_for_result",
    "switching_band_center",
    "tool_frame",
]
