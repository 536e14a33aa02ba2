"""The typed result of a closed-loop run, and saving it (``.npz``, CSV) with its metadata."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import zipfile
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .errors import InvalidArgument
from .files import atomic_write
from .robot import wrap_angle
from .trajectories import Reference

__all__ = [
    "JointBook",
    "LimitViolation",
    "SimulationResult",
    "ToolPath",
    "build_result",
    "limit_violations",
    "load_result",
    "logged_positions",
    "orientation_angle",
    "save_csv",
    "save_npz",
]

FORMAT_VERSION = 3
"""Result files written now: version 2 adds the tool path (optional arrays ``tool_*``), version 3
the joints' position limits (``position_lower``, ``position_upper``), so a file read back finds its
limit violations as the run did."""

READABLE_VERSIONS = (1, 2, 3)
"""Result file versions :func:`load_result` reads; version 1 files have no tool path."""


class LimitViolation(NamedTuple):
    """A joint that left its URDF position limits during a run.

    Attributes:
        joint: the joint's name.
        first_time: the first tick outside the limits [s].
        largest_excursion: how far past the nearer limit it went at most [rad or m] (> 0).
    """

    joint: str
    first_time: float
    largest_excursion: float


def limit_violations(joint_names, position: np.ndarray, t: np.ndarray, lower, upper) -> tuple[LimitViolation, ...]:
    """Every joint whose coordinate in ``position`` (ticks x joints) left ``[lower, upper]``."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    with np.errstate(invalid="ignore"):  # continuous joints have infinite limits
        excursion = np.maximum(position - upper, lower - position)
    out = []
    for j in np.flatnonzero((excursion > 0).any(axis=0)):
        outside = np.flatnonzero(excursion[:, j] > 0)
        out.append(LimitViolation(joint_names[j], float(t[outside[0]]), float(excursion[:, j].max())))
    return tuple(out)


def logged_positions(robot, q_log: np.ndarray, desired_start: np.ndarray) -> np.ndarray:
    """Joint coordinates of logged configurations (ticks x nq): continuous joints unwrapped, on the reference's turn."""
    if not robot.has_continuous:
        return q_log
    position = robot.coordinates(q_log)
    for j in robot.continuous_joints:
        angle = np.unwrap(position[:, j])
        turns = np.round((desired_start[j] - angle[0]) / (2 * np.pi))
        position[:, j] = angle + 2 * np.pi * turns
    return position


def orientation_angle(desired_rotation: np.ndarray, actual_rotation: np.ndarray) -> np.ndarray:
    """Angle of ``R_desired^T R_actual`` per tick [rad], in [0, pi].

    From ``atan2(sin, cos)`` of the relative rotation (its skew part's norm and ``(trace - 1) / 2``),
    accurate at small angles where ``arccos`` of the trace loses half the digits.
    """
    relative = np.einsum("...ji,...jk->...ik", desired_rotation, actual_rotation)
    skew = 0.5 * np.stack(
        [
            relative[..., 2, 1] - relative[..., 1, 2],
            relative[..., 0, 2] - relative[..., 2, 0],
            relative[..., 1, 0] - relative[..., 0, 1],
        ],
        axis=-1,
    )
    cosine = 0.5 * (np.trace(relative, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(np.linalg.norm(skew, axis=-1), cosine)


class ToolPath(NamedTuple):
    """The tool frame's pose along a run, actual and desired, in the world frame.

    Computed from the logged joints by forward kinematics (:func:`scara_pin.metrics.tool_path`):
    actual from ``q``, desired from the reference's joint coordinates.

    Attributes:
        frame: the frame's name in the robot model.
        position: actual origin per tick [m], (N, 3).
        rotation: actual orientation per tick, (N, 3, 3).
        desired_position: desired origin per tick [m], (N, 3).
        desired_rotation: desired orientation per tick, (N, 3, 3).
    """

    frame: str
    position: np.ndarray
    rotation: np.ndarray
    desired_position: np.ndarray
    desired_rotation: np.ndarray

    @property
    def position_error(self) -> np.ndarray:
        """``actual - desired`` origin per tick, world axes [m], (N, 3)."""
        return self.position - self.desired_position

    @property
    def position_error_norm(self) -> np.ndarray:
        """Distance between the actual and the desired origin per tick [m], (N,)."""
        return np.linalg.norm(self.position_error, axis=1)

    @property
    def orientation_error(self) -> np.ndarray:
        """Angle of ``R_desired^T R_actual`` per tick [rad], (N,)."""
        return orientation_angle(self.desired_rotation, self.rotation)


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Everything a closed-loop run produced, sampled at the control ticks.

    ``tau[k]`` is the torque held on ``[t[k], t[k+1])``; ``q[k]``, ``v[k]`` the state the
    controller measured at ``t[k]``.

    Attributes:
        robot: plant name. controller: controller name.
        joint_names: one per joint coordinate. joint_kinds: "revolute", "continuous", "prismatic".
        t: tick times [s], shape (N,).
        q: Pinocchio configurations, (N, nq). position: joint coordinates, (N, nv).
        v: joint velocities, (N, nv).
        reference: desired joint coordinates, velocities and accelerations, (N, nv) each.
        tau: applied (limited) torques, (N, nv). saturated: torque at its limit, (N, nv).
        sigma: the sliding variable for sliding-mode controllers, else None.
        effort_limit: per-joint limits [N m or N].
        control_period, plant_step: [s]. integrator: its name.
        wall_time_s: wall time of the simulation loop itself [s].
        parameters: the controller's gains. metadata: whatever reproduces the run.
        joint_limit_violations: joints that left their URDF position limits (none: empty).
        tool: the tool frame's actual and desired path, where it was computed
            (:func:`scara_pin.metrics.with_tool_path`), else None.
        position_limits: the joints' (lower, upper) position limits [rad or m] the violations were
            found against; None in a file older than format 3.
    """

    robot: str
    controller: str
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    position: np.ndarray
    v: np.ndarray
    reference: Reference
    tau: np.ndarray
    saturated: np.ndarray
    sigma: np.ndarray | None
    effort_limit: np.ndarray
    control_period: float
    plant_step: float
    integrator: str
    wall_time_s: float
    parameters: dict[str, Any]
    metadata: dict[str, Any]
    joint_limit_violations: tuple[LimitViolation, ...] = ()
    tool: ToolPath | None = None
    position_limits: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def position_error(self) -> np.ndarray:
        """``actual - desired`` per tick and joint; wrapped to [-pi, pi) on continuous joints."""
        error = self.position - self.reference.q
        wrap = np.array([k == "continuous" for k in self.joint_kinds])
        if wrap.any():
            error[:, wrap] = wrap_angle(error[:, wrap])
        return error

    @property
    def velocity_error(self) -> np.ndarray:
        """``actual - desired`` joint velocity per tick."""
        return self.v - self.reference.v

    @property
    def sim_time_s(self) -> float:
        """Simulated time [s]."""
        return float(self.t[-1] - self.t[0])


class JointBook(NamedTuple):
    """What a result knows of the arm's joints: names, kinds and position limits.

    :func:`build_result` reads these from the :class:`~scara_pin.robot.Robot` that ran, and
    :func:`load_result` from the file (the limits since result format 3; ``None`` in older files,
    whose limit violations were saved as found).

    Attributes:
        names: one per joint coordinate.
        kinds: ``"revolute"``, ``"continuous"`` or ``"prismatic"`` per joint.
        lower: the position limits [rad or m], (nv,), or None.
        upper: the same, upper.
    """

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    lower: np.ndarray | None
    upper: np.ndarray | None

    @classmethod
    def of(cls, robot) -> JointBook:
        """The joints of a :class:`~scara_pin.robot.Robot`."""
        return cls(
            tuple(robot.joint_names),
            tuple(k.value for k in robot.joint_kinds),
            np.array(robot.position_lower, dtype=float),
            np.array(robot.position_upper, dtype=float),
        )


def build_result(
    plant,
    *,
    controller: str,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    reference: Reference,
    tau: np.ndarray,
    sigma: np.ndarray | None,
    effort_limit: np.ndarray,
    control_period: float,
    plant_step: float,
    integrator: str,
    wall_time_s: float,
    parameters: dict[str, Any],
    metadata: dict[str, Any],
    position: np.ndarray | None = None,
    robot_name: str | None = None,
    violations: tuple[LimitViolation, ...] | None = None,
    tool: ToolPath | None = None,
) -> SimulationResult:
    """A run's result from its logs: the one place a :class:`SimulationResult` is assembled.

    The simulation, the control loop, ``ros-sim`` and :func:`load_result` call it. From the logs
    it derives the joint coordinates (continuous joints unwrapped on the reference's turn,
    :func:`logged_positions`), the ticks at the effort limit and the joints that left their
    position limits (:func:`limit_violations`), all on ``plant``'s joints.

    Args:
        plant: the :class:`~scara_pin.robot.Robot` that ran (its name, joints and position limits),
            or, for a log read back from a file, its :class:`JointBook`.
        controller: the law's name.
        t: tick times [s], (N,).
        q: logged configurations, (N, nq).
        v: logged joint velocities, (N, nv).
        reference: desired coordinates, velocities and accelerations per tick, (N, nv) each.
        tau: applied torques, (N, nv).
        sigma: the sliding variable per tick, or None.
        effort_limit: the limits the law clamps to [N m or N], (nv,).
        control_period: [s].
        plant_step: [s].
        integrator: its name (``"hardware"`` for a real arm).
        wall_time_s: wall time of the loop [s].
        parameters: the law's gains.
        metadata: whatever reproduces the run.
        position: the joint coordinates, when they were derived already (a file's); default:
            from ``q`` on ``plant`` (a Robot).
        robot_name: the arm's name, with a :class:`JointBook` (default: ``plant.name``).
        violations: the limit violations a file older than format 3 saved (its book has no
            limits); default: found from ``position`` and the book's limits.
        tool: the tool frame's path, when it was computed.
    """
    book = plant if isinstance(plant, JointBook) else JointBook.of(plant)
    if position is None:
        # An empty log has no first reference sample to unwrap on.
        position = logged_positions(plant, q, reference.q[0]) if len(t) else plant.coordinates(q)
    if violations is None:
        if book.lower is None or book.upper is None:
            raise InvalidArgument("a result without position limits needs the violations found when it ran")
        violations = limit_violations(book.names, position, t, book.lower, book.upper)
    return SimulationResult(
        robot=plant.name if robot_name is None else robot_name,
        controller=controller,
        joint_names=book.names,
        joint_kinds=book.kinds,
        t=t,
        q=q,
        position=position,
        v=v,
        reference=reference,
        tau=tau,
        saturated=np.abs(tau) >= effort_limit,
        sigma=sigma,
        effort_limit=np.array(effort_limit),
        control_period=control_period,
        plant_step=plant_step,
        integrator=integrator,
        wall_time_s=wall_time_s,
        parameters=parameters,
        metadata=metadata,
        joint_limit_violations=violations,
        tool=tool,
        position_limits=None if book.lower is None or book.upper is None else (book.lower, book.upper),
    )


def save_npz(result: SimulationResult, path: str | Path) -> Path:
    """Save every array of ``result`` and its metadata (as JSON) to a ``.npz`` file."""
    path = Path(path)
    if path.suffix != ".npz":
        raise InvalidArgument(f"result file must end in .npz, got '{path}'")
    header = {
        "format_version": FORMAT_VERSION,
        "robot": result.robot,
        "controller": result.controller,
        "joint_names": list(result.joint_names),
        "joint_kinds": list(result.joint_kinds),
        "control_period": result.control_period,
        "plant_step": result.plant_step,
        "integrator": result.integrator,
        "wall_time_s": result.wall_time_s,
        "parameters": result.parameters,
        "metadata": result.metadata,
        "joint_limit_violations": [v._asdict() for v in result.joint_limit_violations],
    }
    if result.tool is not None:
        header["tool_frame"] = result.tool.frame
    arrays = {
        "t": result.t,
        "q": result.q,
        "position": result.position,
        "v": result.v,
        "reference_q": result.reference.q,
        "reference_v": result.reference.v,
        "reference_a": result.reference.a,
        "tau": result.tau,
        "saturated": result.saturated,
        "effort_limit": result.effort_limit,
        "header": np.array(json.dumps(header)),
    }
    if result.position_limits is not None:
        arrays["position_lower"], arrays["position_upper"] = result.position_limits
    if result.sigma is not None:
        arrays["sigma"] = result.sigma
    if result.tool is not None:
        arrays.update({f"tool_{name}": getattr(result.tool, name) for name in _TOOL_ARRAYS})

    def write(tmp: str) -> None:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]

    return atomic_write(path, write)


_HEADER_KEYS = {
    "format_version": int,
    "robot": str,
    "controller": str,
    "joint_names": list,
    "joint_kinds": list,
    "control_period": float,
    "plant_step": float,
    "integrator": str,
    "wall_time_s": float,
    "parameters": dict,
    "metadata": dict,
}
_ARRAYS = ("t", "q", "position", "v", "reference_q", "reference_v", "reference_a", "tau", "saturated", "effort_limit")
_TOOL_ARRAYS = ("position", "rotation", "desired_position", "desired_rotation")


def _bad(path: Path, why: str) -> InvalidArgument:
    return InvalidArgument(f"'{path}' is not a scara_pin result file: {why}")


def _member_headers(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each array's declared shape and dtype, read from the archive without reading the data."""
    out = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                if not info.filename.endswith(".npy"):
                    raise _bad(path, f"unexpected member '{info.filename}'")
                with archive.open(info) as member:
                    version = np.lib.format.read_magic(member)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(member)
                    elif version == (2, 0):
                        shape, _, dtype = np.lib.format.read_array_header_2_0(member)
                    else:
                        raise _bad(path, f"member '{info.filename}' has .npy format {version}")
                if dtype.hasobject:
                    raise _bad(path, f"member '{info.filename}' holds Python objects")
                declared = math.prod(shape) * dtype.itemsize
                if declared > info.file_size:
                    raise _bad(path, f"member '{info.filename}' declares {shape}, more data than it holds")
                out[info.filename[: -len(".npy")]] = (tuple(shape), dtype)
    except (zipfile.BadZipFile, EOFError) as exc:
        raise _bad(path, f"not a complete .npz archive ({exc})") from None
    except ValueError as exc:  # a member whose .npy header is broken
        raise _bad(path, f"broken array header ({exc})") from None
    return out


def load_result(path: str | Path) -> SimulationResult:
    """Read a result written by :func:`save_npz`, checking it before reading its arrays.

    Raises:
        InvalidArgument: the file is missing, is not a complete .npz of a scara_pin result, or
            its header or arrays are not what a result holds (one line naming what is wrong).
    """
    path = Path(path)
    if not path.exists():
        raise InvalidArgument(f"no result file '{path}'")
    if path.is_dir():
        raise InvalidArgument(f"'{path}' is a folder, not a result file")
    try:
        members = _member_headers(path)
    except OSError as exc:
        raise InvalidArgument(f"cannot read '{path}': {exc.strerror}") from None
    if "header" not in members:
        raise _bad(path, "no header")
    missing = [name for name in _ARRAYS if name not in members]
    if missing:
        raise _bad(path, f"missing arrays {missing}")
    shape, dtype = members["header"]
    if shape != () or dtype.kind != "U":
        raise _bad(path, "the header is not a JSON text")
    try:
        with np.load(path, allow_pickle=False) as archive:
            header = json.loads(str(archive["header"]))
            if not isinstance(header, dict):
                raise _bad(path, "the header is not a JSON object")
            if header.get("format_version") not in READABLE_VERSIONS:
                raise InvalidArgument(
                    f"'{path}' has result format {header.get('format_version')!r}; this version reads "
                    f"{', '.join(map(str, READABLE_VERSIONS))}"
                )
            for key, kind in _HEADER_KEYS.items():
                value = header.get(key)
                if not isinstance(value, kind) and not (kind is float and isinstance(value, int)):
                    raise _bad(path, f"header key '{key}' missing or not a {kind.__name__}")
            _check_shapes(path, header, members)
            arrays = {key: archive[key] for key in archive.files if key != "header"}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        if isinstance(exc, InvalidArgument):
            raise
        raise _bad(path, str(exc)) from None
    limits = "position_lower" in arrays
    book = JointBook(
        tuple(header["joint_names"]),
        tuple(header["joint_kinds"]),
        arrays["position_lower"] if limits else None,
        arrays["position_upper"] if limits else None,
    )
    return build_result(
        book,
        robot_name=header["robot"],
        controller=header["controller"],
        t=arrays["t"],
        q=arrays["q"],
        position=arrays["position"],
        v=arrays["v"],
        reference=Reference(arrays["reference_q"], arrays["reference_v"], arrays["reference_a"]),
        tau=arrays["tau"],
        sigma=arrays.get("sigma"),
        effort_limit=arrays["effort_limit"],
        control_period=float(header["control_period"]),
        plant_step=float(header["plant_step"]),
        integrator=header["integrator"],
        wall_time_s=float(header["wall_time_s"]),
        parameters=header["parameters"],
        metadata=header["metadata"],
        violations=None if limits else _violations(path, header.get("joint_limit_violations", [])),
        tool=_tool(header, arrays),
    )


def _tool(header: dict, arrays: dict) -> ToolPath | None:
    """The tool path of a file that has one (checked by :func:`_check_shapes`)."""
    if "tool_frame" not in header:
        return None
    return ToolPath(header["tool_frame"], *(arrays[f"tool_{name}"] for name in _TOOL_ARRAYS))


def _violations(path: Path, rows) -> tuple[LimitViolation, ...]:
    try:
        return tuple(
            LimitViolation(str(r["joint"]), float(r["first_time"]), float(r["largest_excursion"])) for r in rows
        )
    except (TypeError, KeyError, ValueError):
        raise _bad(path, "joint_limit_violations is not a list of {joint, first_time, largest_excursion}") from None


def _check_shapes(path: Path, header: dict, members: dict) -> None:
    nv = len(header["joint_names"])
    if nv == 0 or len(header["joint_kinds"]) != nv:
        raise _bad(path, "joint_names and joint_kinds must be equally long and not empty")
    t_shape = members["t"][0]
    if len(t_shape) != 1 or t_shape[0] < 1:
        raise _bad(path, f"t has shape {t_shape}, expected (N,)")
    n = t_shape[0]
    expected: dict[str, tuple[int, ...]] = {name: (n, nv) for name in _ARRAYS if name not in ("t", "q", "effort_limit")}
    expected["effort_limit"] = (nv,)
    limits = [name for name in ("position_lower", "position_upper") if name in members]
    if len(limits) == 1:
        raise _bad(path, "position_lower and position_upper come together")
    for name in limits:
        expected[name] = (nv,)
    if "sigma" in members:
        expected["sigma"] = (n, nv)
    tool = [f"tool_{name}" for name in _TOOL_ARRAYS]
    present = [name for name in tool if name in members]
    if "tool_frame" in header or present:
        if not isinstance(header.get("tool_frame"), str) or len(present) != len(tool):
            raise _bad(path, f"a tool path needs a header key 'tool_frame' (a name) and the arrays {tool}")
        for name in tool:
            expected[name] = (n, 3, 3) if name.endswith("rotation") else (n, 3)
    for name, shape in expected.items():
        if members[name][0] != shape:
            raise _bad(path, f"{name} has shape {members[name][0]}, expected {shape}")
    q_shape = members["q"][0]
    if len(q_shape) != 2 or q_shape[0] != n or q_shape[1] < nv:
        raise _bad(path, f"q has shape {q_shape}, expected ({n}, nq >= {nv})")
    for name, (_, dtype) in members.items():
        if name != "header" and dtype.kind not in "fb":
            raise _bad(path, f"{name} has dtype {dtype}, expected numbers")


def save_csv(result: SimulationResult, path: str | Path) -> Path:
    """Save the time series as CSV, one row per tick, metadata in ``#`` header lines.

    Columns: time, then per joint position, desired position, velocity, desired velocity,
    torque (and sigma for sliding-mode runs); with a tool path, the tool's origin actual and
    desired [m], its position error [mm] and orientation error [mrad].
    """
    path = Path(path)
    columns = ["t"]
    blocks = []
    names = result.joint_names
    for label, values in (
        ("q", result.position),
        ("q_ref", result.reference.q),
        ("v", result.v),
        ("v_ref", result.reference.v),
        ("tau", result.tau),
        ("sigma", result.sigma),
    ):
        if values is None:
            continue
        columns += [f"{label}_{name}" for name in names]
        blocks.append(values)
    tool = result.tool
    if tool is not None:
        columns += [f"tool_{axis}" for axis in "xyz"] + [f"tool_{axis}_ref" for axis in "xyz"]
        columns += ["tool_position_error_mm", "tool_orientation_error_mrad"]
        blocks += [tool.position, tool.desired_position, 1e3 * tool.position_error_norm, 1e3 * tool.orientation_error]
    table = np.column_stack([result.t, *blocks])

    def write(tmp: str) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            handle.write(f"# robot={result.robot} controller={result.controller} ")
            handle.write(f"control_period={result.control_period} plant_step={result.plant_step}\n")
            handle.write(f"# parameters={json.dumps(result.parameters)}\n")
            if tool is not None:
                handle.write(f"# tool_frame={tool.frame} (tool_x..z: its origin in the world frame [m])\n")
            writer = csv.writer(handle)
            writer.writerow(columns)
            writer.writerows(table.tolist())

    return atomic_write(path, write)
