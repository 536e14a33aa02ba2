"""The tracking scene in meshcat: the arm on the actual motion, a ghost on the reference, tool paths.

Geometry comes in through Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer`; the
motion is a meshcat :class:`~meshcat.animation.Animation` (play, pause and scrub from the
viewer's controls); the playback page is meshcat's own static HTML of that scene.
"""

from __future__ import annotations

import contextlib
import dataclasses
import html
import io
import math
import typing
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument, MissingDependency
from ..files import atomic_write
from ..results import SimulationResult, ToolPath
from ..robot import Robot
from .server import LocalServer

__all__ = ["TrackingScene", "export_html", "legend_html", "robot_for_result", "tool_frame"]

ACTUAL_ROOT = "actual"
GHOST_ROOT = "reference"
GHOST_COLOR = 0x12B886
"""The reference arm's colour (teal), unlike any link colour of the catalog's arms."""
GHOST_OPACITY = 0.3
ACTUAL_PATH_COLOR = 0xE8590C
DESIRED_PATH_COLOR = 0x1C7ED6
DESIRED_DOT_SPACING = 0.02
"""Time between the dots of the desired tool path [s]."""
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
    """The frame drawn as the tool by default: :meth:`Robot.tool_frame` (the last frame on the last joint)."""
    return robot.tool_frame()


def _joint_positions(robot: Robot, configurations: np.ndarray) -> np.ndarray:
    model, data = robot.model, robot.model.createData()
    points: list[np.ndarray] = []
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        points.extend(placement.translation.copy() for placement in data.oMi[1:])
    return np.array(points)


def _plain_geometry(visualizer, visual, geometry):
    """A visual's shape as meshcat geometry that takes a material: primitives, or the mesh file's triangles."""
    path = visual.meshPath
    suffix = Path(path).suffix.lower() if path else ""
    loaders = {".dae": geometry.DaeMeshGeometry, ".stl": geometry.StlMeshGeometry, ".obj": geometry.ObjMeshGeometry}
    if suffix in loaders:
        return loaders[suffix].from_file(path)
    return visualizer.loadPrimitive(visual)  # None (with Pinocchio's warning) for a shape meshcat lacks


def _overlay_points_material(geometry, *, size: float, color: int):
    """Meshcat's points material in one colour (not per vertex), drawn over the scene."""

    class OverlayPointsMaterial(geometry.PointsMaterial):
        def lower(self, object_data):
            data = super().lower(object_data)
            data.update(vertexColors=0, transparent=True, depthTest=False, depthWrite=False)
            return data

    return OverlayPointsMaterial(size=size, color=color)


def _dot_size(points: np.ndarray) -> float:
    """Size of the desired path's dots [m]: about 1 % of the motion's extent, at least 4 mm."""
    extent = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) if len(points) else 0.0
    return max(0.004, 0.012 * extent)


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
        self._actual = self._load(MeshcatVisualizer, ACTUAL_ROOT)
        self._ghost: typing.Any = None

    def _load(self, visualizer_class, root: str):
        robot = self.robot
        visualizer = visualizer_class(robot.model, robot.collision_model, robot.visual_model, copy_models=True)
        visualizer.initViewer(viewer=self.viewer)
        visualizer.loadViewerModel(rootNodeName=root)
        return visualizer

    def _load_ghost(self, visualizer_class):
        """The reference arm: every visual in one translucent colour, drawn over the actual arm.

        Where the arm tracks well the two coincide; a ghost drawn with the depth test would then
        fight the arm's surfaces (stripes) or hide inside it. Without the depth test it is always
        seen, as a tint on the arm where they coincide and as a second arm where they do not.
        Meshes become plain geometry (textures and their own colours dropped) so the material applies.
        """
        meshcat, _ = _meshcat()
        geometry = meshcat.geometry
        ghost = self._load(visualizer_class, GHOST_ROOT)
        material = geometry.MeshPhongMaterial(
            color=GHOST_COLOR, opacity=GHOST_OPACITY, transparent=True, depthTest=False, depthWrite=False
        )
        for visual in ghost.visual_model.geometryObjects:
            node = self.viewer[ghost.getViewerNodeName(visual, pin.GeometryType.VISUAL)]
            shape = _plain_geometry(ghost, visual, geometry)
            if visual.parentJoint == 0 or shape is None:  # the fixed base is where the arm's is: not drawn twice
                node.set_property("visible", False)
            else:
                node.set_object(shape, material)
        return ghost

    @property
    def url(self) -> str:
        """The page of the live viewer."""
        return self.viewer.url()

    def display(self, q) -> None:
        """Show the arm at configuration ``q`` (size nq)."""
        q, _ = self.robot.check_state(q, np.zeros(self.robot.nv))
        self._actual.display(q)

    def show_result(self, result: SimulationResult, *, fps: int = ANIMATION_FPS, play: bool = True) -> ToolPath:
        """Animate ``result`` with play, pause and scrub controls.

        The arm follows the actual motion, a translucent teal ghost the reference (drawn over the
        arm); the tool frame's paths are drawn, actual as an orange line, desired as blue dots
        every 20 ms. ``play=False`` leaves the scene at the start until play is pressed.

        Returns:
            the tool path drawn (the result's, or computed on this scene's robot).
        """
        meshcat, MeshcatVisualizer = _meshcat()
        if result.q.shape[1] != self.robot.nq or tuple(result.joint_names) != self.robot.joint_names:
            raise InvalidArgument(
                f"result joints {list(result.joint_names)} do not match robot {self.robot.name}'s "
                f"{list(self.robot.joint_names)}"
            )
        if self._ghost is None:
            self._ghost = self._load_ghost(MeshcatVisualizer)
        ghost = self._ghost
        robot = self.robot
        desired = np.array([robot.configuration(c) for c in result.reference.q])
        tool = result.tool
        if tool is None:
            from ..metrics import tool_path

            tool = tool_path(result, robot, result.metadata.get("scenario", {}).get("tool_frame"))
        actual_path, desired_path = tool.position, tool.desired_position
        geometry = meshcat.geometry
        # The paths are drawn last and over everything (the arms would hide them where they
        # pass under a link); the desired one as dots: where the tool tracks it to a millimetre a
        # line would lie under the actual one and not be seen.
        overlay = {"transparent": True, "depthTest": False, "depthWrite": False}
        self.viewer["tool_path/actual"].set_object(
            geometry.Line(
                geometry.PointsGeometry(actual_path.T.astype(np.float32)),
                geometry.LineBasicMaterial(color=ACTUAL_PATH_COLOR, linewidth=3, **overlay),
            )
        )
        every = max(1, round(DESIRED_DOT_SPACING / max(result.control_period, 1e-12)))
        dots = desired_path[::every].T.astype(np.float32)
        self.viewer["tool_path/desired"].set_object(
            geometry.Points(
                geometry.PointsGeometry(dots),
                _overlay_points_material(geometry, size=_dot_size(desired_path), color=DESIRED_PATH_COLOR),
            )
        )
        for name in ("tool_path/actual", "tool_path/desired"):
            self.viewer[name].set_property("renderOrder", 2)  # after the ghost, also drawn without depth test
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
        self._place(self.viewer, self._actual, result.q[0])
        self._place(self.viewer, ghost, desired[0])
        self.viewer.set_animation(animation, play=play, repetitions=1)
        return tool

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

    The page opens at the start of the run (play it from Open Controls > Animations) with a
    legend: what is drawn, the run and the tool's error.

    Raises:
        InvalidArgument: the path does not end in ``.html`` or its folder is missing.
    """
    path = Path(path)
    if path.suffix.lower() != ".html":
        raise InvalidArgument(f"playback page must end in .html, got '{path}'")
    scene = TrackingScene(robot)
    try:
        tool = scene.show_result(result, play=False)
        page = _with_legend(scene.static_html(), legend_html(result, tool))
    finally:
        scene.close()

    def write(tmp: str) -> None:
        Path(tmp).write_text(page, encoding="utf-8")

    return atomic_write(path, write)


def legend_html(result: SimulationResult, tool: ToolPath) -> str:
    """The page's legend: the run, what each drawn thing is, the tool's error (an HTML block)."""
    from ..metrics import tool_metrics
    from .figures import plant_label

    metrics = tool_metrics(dataclasses.replace(result, tool=tool))
    title = (
        f"{result.robot}, controller {result.controller}, {plant_label(result)}, "
        f"control period {result.control_period * 1e3:g} ms"
    )
    swatch = '<span style="display:inline-block;width:22px;margin-right:6px;vertical-align:middle;{}"></span>'
    rows = [
        (swatch.format("height:12px;background:#9aa5b1"), "the arm: the actual motion"),
        (
            swatch.format(f"height:12px;background:#{GHOST_COLOR:06x};opacity:{GHOST_OPACITY + 0.2}"),
            "the reference arm (drawn over the arm; a tint where they coincide)",
        ),
        (swatch.format(f"height:3px;background:#{ACTUAL_PATH_COLOR:06x}"), f"tool path ({tool.frame}), actual"),
        (
            swatch.format(
                f"height:6px;width:6px;margin-left:8px;margin-right:14px;background:#{DESIRED_PATH_COLOR:06x}"
            ),
            f"tool path, desired (a dot every {DESIRED_DOT_SPACING * 1e3:g} ms)",
        ),
    ]
    lines = "".join(f"<div>{mark}{html.escape(text)}</div>" for mark, text in rows)
    error = (
        f"tool error: max {metrics.max_position_error_mm:.3g} mm, {metrics.max_orientation_error_mrad:.3g} mrad; "
        f"final {metrics.final_position_error_mm:.3g} mm, {metrics.final_orientation_error_mrad:.3g} mrad"
    )
    return (
        '<div id="scara-pin-legend" style="position:fixed;left:10px;bottom:10px;z-index:10;padding:8px 10px;'
        "background:rgba(255,255,255,0.88);border-radius:4px;font:13px/1.5 sans-serif;color:#212529;"
        'pointer-events:none">'
        f'<div style="font-weight:bold">{html.escape(title)}</div>{lines}'
        f"<div>{html.escape(error)}</div>"
        '<div style="color:#555">t = 0 at opening: play it from Open Controls &gt; Animations</div></div>'
    )


def _with_legend(page: str, legend: str) -> str:
    """``page`` with ``legend`` placed over the viewer (before the closing body tag)."""
    head, tag, tail = page.rpartition("</body>")
    if not tag:
        raise InvalidArgument("meshcat's page has no </body>: cannot place the legend")
    return head + legend + tag + tail
