"""Reference trajectories: LSPB (the paper's eq. 24), quintic, waypoints, jerk-limited, time-optimal, tool paths.

Timed points are what a ``trajectory_msgs/JointTrajectory`` carries. Jerk-limited moves use
Ruckig and time-optimal ones TOPP-RA; :class:`TimeScaled` runs any of them faster or slower.
"""

from .base import PointToPoint, Reference, Trajectory
from .jerk_limited import JerkLimited
from .lspb import LSPB
from .path import JointPath, PathTrajectory
from .piecewise import Piecewise
from .quintic import Quintic
from .scaled import TimeScaled
from .time_optimal import TimeOptimalLaw
from .timed import TimedPoints
from .tool_path import ToolPath, ToolWaypoint

__all__ = [
    "LSPB",
    "JerkLimited",
    "JointPath",
    "PathTrajectory",
    "Piecewise",
    "PointToPoint",
    "Quintic",
    "Reference",
    "TimeOptimalLaw",
    "TimeScaled",
    "TimedPoints",
    "ToolPath",
    "ToolWaypoint",
    "Trajectory",
]
