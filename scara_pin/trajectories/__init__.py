"""Reference trajectories: synchronised LSPB (the paper's eq. 24), minimum-jerk quintic, waypoints."""

from .base import PointToPoint, Reference, Trajectory
from .lspb import LSPB
from .piecewise import Piecewise
from .quintic import Quintic

__all__ = ["LSPB", "Piecewise", "PointToPoint", "Quintic", "Reference", "Trajectory"]
