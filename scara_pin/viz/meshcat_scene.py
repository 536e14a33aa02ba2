"""The tracking scene in meshcat: the arm on the actual motion, a ghost on the reference, tool paths.

Geometry comes in through Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer`; the
motion is a meshcat :class:`~meshcat.animation.Animation` (play, pause and scrub from the
viewer's controls); the playback page is meshcat's own static HTML of that scene.
"""

from __future__ import annotations

import contextlib
import io
import math
import typing
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument, MissingDependency
from ..files import atomic_write
from ..results import SimulationResult
from ..robot import Robot
from .server import LocalServer

__all__ = ["TrackingScene", "export_html", "robot_for_result", "tool_frame"]

ACTUAL_ROOT = "actual"
GHOST_ROOT = "reference"
GHOST_COLOR = [0.35, 0.75, 1.0, 0.35]
ACTUAL_PATH_COLOR = 0xE8590C
DESIRED_PATH_COLOR = 0x1C7ED6
ANIMATION_FPS = 30


def _meshcat():
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError:
        raise MissingDependency("meshcat is not installed; pip install 'scara_pin[viz]'") from None
    return meshcat, MeshcatVisualizer


def tool_frame(robot: Robot) -> int:
    """The frame drawn as the tool: the last frame attached to the last joint."""
    model = robot.model
    last_joint = model.njoints - 1
    candidates = [i for i, frame in enumerate(model.frames) if frame.parentJoint == last_joint]
    return candidates[-1]


def _tool_positions(robot: Robot, configurations: np.ndarray, frame: int) -> np.ndarray:
    model, data = robot.model, robot.model.createData()
    points = np.empty((len(configurations), 3))
    for i, q in enumerate(configurations):
        pin.framesForwardKinematics(model, data, q)
        points[i] = data.oMf[frame].translation
    return points


def _joint_positions(robot: Robot, configurations: np.ndarray) -> np.ndarray:
    model, data = robot.model, robot.model.createData()
    points: list[np.ndarray] = []
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        points.extend(placement.translation.copy() for placement in data.oMi[1:])
    return np.array(points)


class TrackingScene:
    """A robot, its ghost and the tool paths in one meshcat viewer.

    Args:
        robot: the robot drawn (the plant of the result, or its nominal model).
        viewer: a :class:`meshcat.Visualizer`; ``None`` starts a localhost-only server.
    """

    def __init__(self, robot: Robot, viewer=None) -> None:
        meshcat, MeshcatVisualizer = _meshcat()
        self.robot = robot
        self.server = None
        if viewer is None:
            self.server = LocalServer()
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; callers decide
                viewer = meshcat.Visualizer(zmq_url=self.server.zmq_url)
        self.viewer = viewer
        self._actual = self._load(MeshcatVisualizer, ACTUAL_ROOT, None)
        self._ghost: typing.Any = None

    def _load(self, visualizer_class, root: str, color):
        robot = self.robot
        visualizer = visualizer_class(robot.model, robot.collision_model, robot.visual_model, copy_models=True)
        visualizer.initViewer(viewer=self.viewer)
        visualizer.loadViewerModel(rootNodeName=root, visual_color=color)
        return visualizer

    @property
    def url(self) -> str:
        """The page of the live viewer."""
        return self.viewer.url()

    def display(self, q) -> None:
        """Show the arm at configuration ``q`` (size nq)."""
        q, _ = self.robot.check_state(q, np.zeros(self.robot.nv))
        self._actual.display(q)

    def show_result(self, result: SimulationResult, *, fps: int = ANIMATION_FPS, play: bool = True) -> None:
        """Animate ``result`` with play, pause and scrub controls.

        The arm follows the actual motion, a translucent ghost the reference; the tool paths are
        drawn as lines (actual orange, desired blue).
        """
        meshcat, MeshcatVisualizer = _meshcat()
        if result.q.shape[1] != self.robot.nq or tuple(result.joint_names) != self.robot.joint_names:
            raise InvalidArgument(
                f"result joints {list(result.joint_names)} do not match robot {self.robot.name}'s "
                f"{list(self.robot.joint_names)}"
            )
        if self._ghost is None:
            self._ghost = self._load(MeshcatVisualizer, GHOST_ROOT, GHOST_COLOR)
        ghost = self._ghost
        robot = self.robot
        desired = np.array([robot.configuration(c) for c in result.reference.q])
        frame = tool_frame(robot)
        actual_path = _tool_positions(robot, result.q, frame)
        desired_path = _tool_positions(robot, desired, frame)
        geometry = meshcat.geometry
        for name, points, color in (
            ("tool_path/desired", desired_path, DESIRED_PATH_COLOR),
            ("tool_path/actual", actual_path, ACTUAL_PATH_COLOR),
        ):
            line = geometry.Line(
                geometry.PointsGeometry(points.T.astype(np.float32)),
                geometry.LineBasicMaterial(color=color, linewidth=3),
            )
            self.viewer[name].set_object(line)
        self._frame_camera(
            np.vstack([actual_path, desired_path, _joint_positions(robot, result.q[:: max(1, len(result.q) // 20)])])
        )

        times = np.arange(0.0, result.t[-1] + 1e-9, 1.0 / fps)
        ticks = np.clip(np.searchsorted(result.t, times), 0, len(result.t) - 1)
        animation = meshcat.animation.Animation(default_framerate=fps)
        for frame_index, tick in enumerate(ticks):
            with animation.at_frame(self.viewer, frame_index) as frame_viewer:
                self._place(frame_viewer, self._actual, result.q[tick])
                self._place(frame_viewer, ghost, desired[tick])
        self._actual.display(result.q[0])
        ghost.display(desired[0])
        self.viewer.set_animation(animation, play=play, repetitions=1)

    @staticmethod
    def _place(frame_viewer, visualizer, q) -> None:
        """Set every visual's transform at configuration ``q`` into an animation frame."""
        pin.forwardKinematics(visualizer.model, visualizer.data, q)
        pin.updateGeometryPlacements(visualizer.model, visualizer.data, visualizer.visual_model, visualizer.visual_data)
        for index, visual in enumerate(visualizer.visual_model.geometryObjects):
            transform = visualizer.visual_data.oMg[index].homogeneous.copy()
            transform[:3, :3] = transform[:3, :3] @ np.diag(visual.meshScale)
            frame_viewer[visualizer.getViewerNodeName(visual, pin.GeometryType.VISUAL)].set_transform(transform)

    def _frame_camera(self, points: np.ndarray) -> None:
        """Aim the default camera at the motion so the arm fills a good part of the view."""
        base = np.zeros(3)
        cloud = np.vstack([points, base])
        low, high = cloud.min(axis=0), cloud.max(axis=0)
        center = 0.5 * (low + high)
        radius = max(0.5 * float(np.linalg.norm(high - low)), 0.3)
        distance = 1.7 * radius / math.tan(math.radians(75.0 / 2))  # meshcat's default 75 deg field of view
        direction = np.array([1.0, -1.4, 1.5])
        offset = distance * direction / np.linalg.norm(direction)
        # This meshcat viewer orbits the world origin and has no camera-target command, so the
        # scene (arm, ghost, paths, floor grid) is shifted to put the motion's centre there.
        shift = pin.SE3(np.eye(3), -center).homogeneous
        self._draw_floor(radius)
        for root in (ACTUAL_ROOT, GHOST_ROOT, "tool_path", "floor"):
            self.viewer[root].set_transform(shift)
        # meshcat's own grid and axes would stay at the origin: our floor replaces them.
        self.viewer["/Grid"].set_property("visible", False)
        self.viewer["/Axes"].set_property("visible", False)
        # The camera sits in a y-up frame: world (x, y, z) is (x, z, -y) there.
        self.viewer["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])

    def _draw_floor(self, radius: float) -> None:
        """A square grid of lines on the world's z = 0 plane, around the base."""
        meshcat, _ = _meshcat()
        geometry = meshcat.geometry
        half = max(0.5, round(2.5 * radius, 1))
        ticks = np.linspace(-half, half, 21)
        segments = []
        for tick in ticks:
            segments += [[tick, -half, 0.0], [tick, half, 0.0], [-half, tick, 0.0], [half, tick, 0.0]]
        points = np.array(segments, dtype=np.float32).T
        grid = geometry.LineSegments(geometry.PointsGeometry(points), geometry.LineBasicMaterial(color=0x9AA5B1))
        self.viewer["floor"].set_object(grid)

    def static_html(self) -> str:
        """Meshcat's self-contained page of the current scene (viewer code and data inlined)."""
        return self.viewer.static_html()

    def close(self) -> None:
        """Stop the server this scene started, if any."""
        if self.server is not None:
            self.server.close()


def robot_for_result(result: SimulationResult) -> Robot:
    """The robot a saved result was simulated with (from its metadata)."""
    from ..robot import load_robot

    spec = result.metadata.get("robot", {})
    locked = spec.get("locked_joints")
    return load_robot(spec.get("spec", result.robot), locked_joints=locked)


def export_html(result: SimulationResult, robot: Robot, path: str | Path) -> Path:
    """Write the animated scene of ``result`` as one HTML file that opens offline.

    Raises:
        InvalidArgument: the path does not end in ``.html`` or its folder is missing.
    """
    path = Path(path)
    if path.suffix.lower() != ".html":
        raise InvalidArgument(f"playback page must end in .html, got '{path}'")
    scene = TrackingScene(robot)
    try:
        scene.show_result(result, play=True)
        html = scene.static_html()
    finally:
        scene.close()

    def write(tmp: str) -> None:
        Path(tmp).write_text(html, encoding="utf-8")

    return atomic_write(path, write)
