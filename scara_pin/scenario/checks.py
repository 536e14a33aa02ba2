"""The checks a scenario's values pass at construction: types, ranges, tables; each names the key it refuses."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..controllers import CONTROLLERS
from ..errors import InvalidArgument, InvalidScenario
from ..planning import TIME_LAWS, TOOL_LIMIT_RANGE
from ..robot import is_real_number
from ..trajectories.scaled import check_speed_scale
from ..trajectories.tool_path import ToolWaypoint

if TYPE_CHECKING:
    from .reference import ReferenceSpec

TOOL_POSE_KEYS = ("position", "orientation", "via")


def listed(value):
    """Tuples back to lists, for plain data."""
    if isinstance(value, tuple):
        return [listed(v) for v in value]
    if isinstance(value, Mapping):
        return {k: listed(v) for k, v in value.items()}
    return value


def plain(value):
    """TOML lists as tuples (PlantSpec's fields are compared and hashed)."""
    if isinstance(value, list):
        return tuple(plain(v) for v in value)
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    return value


def check_string(key: str, value) -> None:
    """``value`` is a non-empty string, or InvalidScenario naming ``key``."""
    if not isinstance(value, str) or not value:
        raise InvalidScenario(f"{key} must be a non-empty string, got {value!r}")


def check_number(key: str, value, *, minimum: float, inclusive: bool = False, unit: str = "") -> None:
    """``value`` is a finite number above ``minimum`` (or at it with ``inclusive``), or InvalidScenario."""
    ok = is_real_number(value) and math.isfinite(value) and (value >= minimum if inclusive else value > minimum)
    if not ok:
        relation = ">=" if inclusive else ">"
        units = f" [{unit}]" if unit else ""
        raise InvalidScenario(f"{key} must be a finite number {relation} {minimum:g}{units}, got {value!r}")


def checked_numbers(key: str, value, *, scalar_ok: bool) -> float | tuple[float, ...]:
    """A number or a list of numbers (never a string, a boolean or a table)."""
    if scalar_ok and is_real_number(value):
        return float(value)
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple, np.ndarray)):
        expected = "a number or a list of numbers" if scalar_ok else "a list of numbers"
        raise InvalidScenario(f"{key} must be {expected}, got {value!r}")
    if not all(is_real_number(x) for x in value):
        raise InvalidScenario(f"{key} must hold numbers only, got {list(value)!r}")
    return tuple(float(x) for x in value)


def check_locked(locked) -> Mapping[str, float] | tuple[str, ...] | None:
    """``locked_joints`` as ``{name: value}``, names, or None; InvalidScenario for anything else."""
    if locked is None:
        return None
    if isinstance(locked, Mapping):
        out = {}
        for name, value in locked.items():
            if not is_real_number(value) or not math.isfinite(value):
                raise InvalidScenario(f"locked_joints.{name} must be a finite number [rad or m], got {value!r}")
            out[str(name)] = float(value)
        return out
    if isinstance(locked, (list, tuple)) and all(isinstance(name, str) for name in locked):
        return tuple(locked)
    raise InvalidScenario(f"locked_joints must be a table {{joint = value}} or a list of joint names, got {locked!r}")


def check_reference(spec: ReferenceSpec) -> ReferenceSpec:
    """``spec`` with its values checked and normalised to tuples and floats; InvalidScenario naming the key."""
    if not isinstance(spec.kind, str) or spec.kind not in TIME_LAWS:
        raise InvalidScenario(f"unknown reference.kind {spec.kind!r}; known: {', '.join(TIME_LAWS)}")
    changes: dict[str, Any] = {}
    for key in ("start", "goal"):
        value = getattr(spec, key)
        changes[key] = None if value is None else checked_numbers(f"reference.{key}", value, scalar_ok=False)
    if spec.waypoints is not None:
        if isinstance(spec.waypoints, (str, Mapping)) or not isinstance(spec.waypoints, (list, tuple)):
            raise InvalidScenario(f"reference.waypoints must be a list of joint vectors, got {spec.waypoints!r}")
        changes["waypoints"] = tuple(
            checked_numbers(f"reference.waypoints[{i}]", point, scalar_ok=False)
            for i, point in enumerate(spec.waypoints)
        )
        if spec.goal is not None:
            raise InvalidScenario("give either reference.goal or reference.waypoints, not both")
    for key in ("max_velocity", "acceleration", "jerk"):
        value = getattr(spec, key)
        changes[key] = None if value is None else checked_numbers(f"reference.{key}", value, scalar_ok=True)
    for key in ("tool_speed", "tool_acceleration", "tool_angular_speed"):
        value = getattr(spec, key)
        if value is not None:
            low, high = TOOL_LIMIT_RANGE
            if not (is_real_number(value) and math.isfinite(value) and low <= value <= high):
                raise InvalidScenario(f"reference.{key} must be a number in [{low:g}, {high:g}], got {value!r}")
            changes[key] = float(value)
    try:
        changes["speed_scale"] = check_speed_scale(spec.speed_scale, "reference.speed_scale")
    except InvalidArgument as exc:
        raise InvalidScenario(str(exc)) from None
    if spec.tool_path is not None:
        changes["tool_path"] = check_tool_path(spec.tool_path)
        if spec.goal is not None or spec.waypoints is not None:
            raise InvalidScenario("give one of reference.goal, reference.waypoints, reference.tool_path")
        if spec.kind == "jerk-limited":
            raise InvalidScenario("a tool path's time law is lspb, quintic or time-optimal, not jerk-limited")
    if spec.kind == "time-optimal":
        given = [k for k in ("max_velocity", "acceleration", "jerk") if getattr(spec, k) is not None]
        if given:
            raise InvalidScenario(f"reference.{given[0]} does not apply to a time-optimal move (the URDF's limits do)")
    if spec.jerk is not None and spec.kind != "jerk-limited":
        raise InvalidScenario(f"reference.jerk applies to kind 'jerk-limited' only, not {spec.kind!r}")
    return dataclasses.replace(spec, **changes) if any(changes[k] is not getattr(spec, k) for k in changes) else spec


def check_tool_path(poses) -> tuple[ToolWaypoint, ...]:
    """The ``tool_path`` list of pose tables as waypoints (values checked by kind and size here)."""
    if isinstance(poses, (str, Mapping)) or not isinstance(poses, (list, tuple)):
        raise InvalidScenario(f"reference.tool_path must be a list of pose tables, got {poses!r}")
    if not poses:
        raise InvalidScenario("reference.tool_path is empty: give at least one pose { position = [x, y, z] }")
    out = []
    for i, pose in enumerate(poses):
        where = f"reference.tool_path[{i}]"
        if isinstance(pose, ToolWaypoint):
            pose = {k: v for k, v in zip(TOOL_POSE_KEYS, pose, strict=True) if v is not None}
        if not isinstance(pose, Mapping):
            raise InvalidScenario(f"{where} must be a table {{ position = [x, y, z] }}, got {pose!r}")
        unknown = sorted(set(pose) - set(TOOL_POSE_KEYS))
        if unknown or "position" not in pose:
            raise InvalidScenario(f"{where} needs a position and may have {list(TOOL_POSE_KEYS)}; got {sorted(pose)}")
        position = checked_numbers(f"{where}.position", pose["position"], scalar_ok=False)
        via = None if pose.get("via") is None else checked_numbers(f"{where}.via", pose["via"], scalar_ok=False)
        for key, point in (("position", position), ("via", via)):
            if isinstance(point, tuple) and (len(point) not in (2, 3) or not all(map(math.isfinite, point))):
                raise InvalidScenario(f"{where}.{key} must be 2 or 3 finite numbers [m], got {list(point)}")
        orientation = pose.get("orientation")
        if orientation is not None:
            orientation = checked_numbers(f"{where}.orientation", orientation, scalar_ok=True)
            values = [orientation] if isinstance(orientation, float) else list(orientation)
            if len(values) not in (1, 3) or not all(map(math.isfinite, values)):
                raise InvalidScenario(
                    f"{where}.orientation must be a yaw or [roll, pitch, yaw], finite [rad], got {orientation!r}"
                )
        out.append(ToolWaypoint(position, orientation, via))  # type: ignore[arg-type]
    return tuple(out)


def check_gains(controller: str, gains) -> dict[str, Any]:
    """``gains`` checked against ``controller``'s declared gains: flags true or false, numbers otherwise."""
    if not isinstance(gains, Mapping):
        raise InvalidScenario(f"gains must be a table, got {gains!r}")
    declared = {gain.name: gain for gain in CONTROLLERS[controller].gains}
    unknown = sorted(set(gains) - set(declared))
    if unknown:
        raise InvalidScenario(
            f"gains {unknown} do not apply to controller '{controller}'; its gains are {list(declared)}"
        )
    out: dict[str, Any] = {}
    for name, value in gains.items():
        if declared[name].flag:
            if not isinstance(value, (bool, np.bool_)):
                raise InvalidScenario(f"gains.{name} must be true or false, got {value!r}")
            out[name] = bool(value)
        else:
            out[name] = checked_numbers(f"gains.{name}", value, scalar_ok=True)
    return out
