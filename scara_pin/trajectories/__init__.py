"""Reference trajectories: synchronised LSPB (the paper's eq. 24), minimum-jerk quintic, waypoints, timed points."""

from .base import PointToPoint, Reference, Trajectory
from .lspb import LSPB
from .piecewise import Piecewise
from .quintic import Quintic
from .timed import TimedPoints

__all__ = ["LSPB", "Piecewise", "PointToPoint", "Quintic", "Reference", "TimedPoints", "Trajectory"]
