"""Tracking and effort metrics of a run: per joint, and of the tool frame in task space.

The tool's error is computed from the logged joints by forward kinematics (:func:`tool_path`):
the actual pose from ``result.q``, the desired pose from the reference's joint coordinates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .errors import InvalidArgument
from .results import SimulationResult, ToolPath
from .robot import Robot

__all__ = [
    "ToolMetrics",
    "TrackingMetrics",
    "tool_metrics",
    "tool_path",
    "tool_paths",
    "tracking_metrics",
    "with_tool_path",
]


@dataclasses.dataclass(frozen=True)
class TrackingMetrics:
    """Per-joint figures of one run (arrays of size nv, in joint units).

    Attributes:
        max_abs_position_error: [rad or m].
        max_abs_velocity_error: [rad/s or m/s].
        rms_position_error: [rad or m].
        final_position_error: error at the last tick (signed) [rad or m].
        max_abs_torque: [N m or N].
        torque_total_variation: sum over ticks of ``|u[k+1] - u[k]|`` [N m or N], the
            chattering measure.
        saturated_fraction: fraction of ticks at the effort limit.
    """

    max_abs_position_error: np.ndarray
    max_abs_velocity_error: np.ndarray
    rms_position_error: np.ndarray
    final_position_error: np.ndarray
    max_abs_torque: np.ndarray
    torque_total_variation: np.ndarray
    saturated_fraction: np.ndarray

    def as_dict(self) -> dict[str, list[float]]:
        """Plain lists, one entry per joint (for JSON)."""
        return {field.name: getattr(self, field.name).tolist() for field in dataclasses.fields(self)}


def _window(result: SimulationResult, start: float, stop: float | None) -> np.ndarray:
    """Ticks with ``start <= t <= stop`` [s] (``stop`` None: the last tick)."""
    stop = result.t[-1] if stop is None else stop
    return (result.t >= start - 1e-12) & (result.t <= stop + 1e-12)


def tracking_metrics(result: SimulationResult, *, start: float = 0.0, stop: float | None = None) -> TrackingMetrics:
    """Metrics of ``result`` over ticks with ``start <= t <= stop`` [s] (default: the whole run)."""
    window = _window(result, start, stop)
    position_error = result.position_error[window]
    velocity_error = result.velocity_error[window]
    tau = result.tau[window]
    return TrackingMetrics(
        max_abs_position_error=np.abs(position_error).max(axis=0),
        max_abs_velocity_error=np.abs(velocity_error).max(axis=0),
        rms_position_error=np.sqrt(np.mean(position_error**2, axis=0)),
        final_position_error=position_error[-1],
        max_abs_torque=np.abs(tau).max(axis=0),
        torque_total_variation=np.abs(np.diff(tau, axis=0)).sum(axis=0),
        saturated_fraction=result.saturated[window].mean(axis=0),
    )


@dataclasses.dataclass(frozen=True)
class ToolMetrics:
    """The tool frame's figures of one run, in task space.

    Position error: the distance between the actual and the desired origin of the frame.
    Orientation error: the angle of ``R_desired^T R_actual``.

    Attributes:
        frame: the frame's name in the robot model.
        max_position_error_mm: [mm].
        rms_position_error_mm: [mm].
        final_position_error_mm: at the last tick [mm].
        max_orientation_error_mrad: [mrad].
        rms_orientation_error_mrad: [mrad].
        final_orientation_error_mrad: at the last tick [mrad].
    """

    frame: str
    max_position_error_mm: float
    rms_position_error_mm: float
    final_position_error_mm: float
    max_orientation_error_mrad: float
    rms_orientation_error_mrad: float
    final_orientation_error_mrad: float

    def as_dict(self) -> dict[str, float | str]:
        """Flat keys prefixed ``tool_`` (for JSON and study rows): ``tool_frame``, ``tool_max_position_error_mm`` ..."""
        return {f"tool_{field.name}": getattr(self, field.name) for field in dataclasses.fields(self)}


def tool_path(result: SimulationResult, robot: Robot, frame: str | None = None) -> ToolPath:
    """The pose of ``frame`` along ``result``, actual and desired, by forward kinematics on ``robot``.

    Args:
        result: the run (its joints must be ``robot``'s).
        robot: the arm's model; only its kinematics is used, so the controller's nominal model
            and the plant give the same path.
        frame: a frame of ``robot.model``; ``None``: the robot's tool (:meth:`Robot.tool_frame`).

    Raises:
        UnknownFrame: no such frame.
        InvalidArgument: the result's joints are not the robot's.
    """
    return tool_paths([result], robot, frame)[0]


def tool_paths(results: Sequence[SimulationResult], robot: Robot, frame: str | None = None) -> list[ToolPath]:
    """:func:`tool_path` of each result; a reference they share (a batch's) is evaluated once."""
    frame_id = robot.frame_id(frame)
    name = robot.model.frames[frame_id].name
    paths: list[ToolPath] = []
    shared: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None
    for result in results:
        if tuple(result.joint_names) != robot.joint_names or result.q.shape[1:] != (robot.nq,):
            raise InvalidArgument(
                f"result joints {list(result.joint_names)} do not match robot {robot.name}'s {list(robot.joint_names)}"
            )
        desired_q = result.reference.q
        if shared is None or not np.array_equal(shared[0], desired_q):
            shared = (desired_q, _frame_poses(robot, robot.configuration(desired_q), frame_id))
        paths.append(ToolPath(name, *_frame_poses(robot, result.q, frame_id), *shared[1]))
    return paths


def _frame_poses(robot: Robot, configurations: np.ndarray, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
    """World position (N, 3) [m] and rotation (N, 3, 3) of one frame at each configuration."""
    model = robot.model
    data = model.createData()
    forward, update = pin.forwardKinematics, pin.updateFramePlacement
    poses = np.empty((len(configurations), 4, 4))
    for k in range(len(configurations)):
        forward(model, data, configurations[k])
        poses[k] = update(model, data, frame_id).homogeneous  # one copy per tick, not two
    return poses[:, :3, 3].copy(), poses[:, :3, :3].copy()


def with_tool_path(result: SimulationResult, robot: Robot, frame: str | None = None) -> SimulationResult:
    """``result`` carrying the tool path of ``frame`` (:func:`tool_path`), for saving, figures and pages."""
    return dataclasses.replace(result, tool=tool_path(result, robot, frame))


def tool_metrics(result: SimulationResult, *, start: float = 0.0, stop: float | None = None) -> ToolMetrics:
    """The tool's metrics over ticks with ``start <= t <= stop`` [s] (default: the whole run).

    Raises:
        InvalidArgument: ``result`` carries no tool path (see :func:`with_tool_path`).
    """
    tool = result.tool
    if tool is None:
        raise InvalidArgument("the result carries no tool path; add it with scara_pin.metrics.with_tool_path")
    window = _window(result, start, stop)
    distance = 1e3 * tool.position_error_norm[window]
    angle = 1e3 * tool.orientation_error[window]
    return ToolMetrics(
        frame=tool.frame,
        max_position_error_mm=float(distance.max()),
        rms_position_error_mm=float(np.sqrt(np.mean(distance**2))),
        final_position_error_mm=float(distance[-1]),
        max_orientation_error_mrad=float(angle.max()),
        rms_orientation_error_mrad=float(np.sqrt(np.mean(angle**2))),
        final_orientation_error_mrad=float(angle[-1]),
    )
