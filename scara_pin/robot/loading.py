"""Loading a robot: a catalog name or a URDF path, read, checked and built into a :class:`Robot`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from .. import catalog
from ..errors import InvalidArgument, InvalidURDF, MissingDependency, RobotNotFound, UnknownJoint
from ..urdf import UrdfDocument, check_urdf_text, quiet_stderr, read_urdf
from .checks import LinkInertial, refuse_impossible_inertials
from .locking import gripper_joints
from .model import Robot
from .values import is_real_number

__all__ = ["load_robot"]


def _link_inertials(urdf_xml: str) -> dict[str, LinkInertial]:
    """Per URDF link, its inertial as written (yourdfpy's model)."""
    import io

    import yourdfpy

    urdf = yourdfpy.URDF.load(io.BytesIO(urdf_xml.encode("utf-8")), build_scene_graph=False, load_meshes=False)
    out = {}
    for link in urdf.robot.links:
        inertial = link.inertial
        has_geometry = bool(link.visuals or link.collisions)
        if inertial is None or inertial.mass is None:
            out[link.name] = LinkInertial(None, None, has_geometry)
        else:
            inertia = None if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
            out[link.name] = LinkInertial(float(inertial.mass), inertia, has_geometry)
    return out


def _build(
    name: str, source: str, document: UrdfDocument, locked: Mapping[str, float | None], package_dirs: Sequence[str]
) -> Robot:
    urdf_xml = document.xml
    with quiet_stderr() as parser_lines:
        try:
            full_model = pin.buildModelFromXML(urdf_xml)
        except (RuntimeError, ValueError) as exc:
            failure: str | None = str(exc)
        else:
            failure = None
    if failure is not None:
        # urdfdom's first line says what is wrong; the exception only that something is.
        detail = next(
            (line.removeprefix("Error:").strip() for line in parser_lines if line.startswith("Error:")), failure
        )
        raise InvalidURDF(f"{source}: Pinocchio cannot read it: {detail}")
    if full_model.njoints <= 1:
        raise InvalidURDF(f"{source}: the URDF has no movable joint")
    inertials = _link_inertials(urdf_xml)
    refuse_impossible_inertials(source, full_model, inertials)
    motors = {}
    if source == "generated":
        from ..models import scara

        motors = {joint: scara.MOTORS[motor] for joint, motor in scara.JOINT_MOTORS.items()}
    return Robot(
        name=name,
        source=source,
        urdf_xml=urdf_xml,
        full_model=full_model,
        locked_joints=locked,
        package_dirs=package_dirs,
        motors=motors,
        link_inertials=inertials,
        missing_limits=document.missing_limits,
        urdf_notes=document.notes,
    )


def load_robot(
    spec: str | Path,
    *,
    locked_joints: Mapping[str, float] | Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
    unlocked_joints: Sequence[str] = (),
) -> Robot:
    """Load a robot by catalog name or URDF path.

    Args:
        spec: ``"scara"`` (the paper's 2-DOF case: joints 3 and 4 locked at
            :data:`scara_pin.catalog.SCARA_2DOF_LOCK`), ``"scara-4dof"``, another name from
            :data:`scara_pin.catalog.CATALOG` (``ur5``, ``panda`` ...), or a path to a URDF.
        locked_joints: joints to lock, as ``{name: value}`` or a list of names (held at zero,
            moved inside the joint's limits). ``None`` keeps the default: the catalog's (Panda's
            fingers, the SCARA's joints 3-4), or for a URDF path its gripper joints found by
            :func:`gripper_joints`; ``{}`` locks nothing.
        package_dirs: extra folders for resolving ``package://`` mesh paths; the
            example-robot-data root and the URDF's folder's ancestors are always searched.
        unlocked_joints: joints to take out of the default lock (with ``locked_joints=None``).

    Raises:
        RobotNotFound: unknown name and no such file (the message lists the known names).
        InvalidURDF: malformed XML, entity declarations, no movable joint, unsupported joints.
        UnknownJoint: a joint to lock does not exist.
    """
    spec_str = str(spec)
    entry = catalog.CATALOG.get(spec_str)
    dirs = [str(d) for d in package_dirs]
    if entry is not None:
        if entry.urdf is None:
            from ..models import scara

            name, source, xml = spec_str, "generated", check_urdf_text(scara.urdf_string(), "generated SCARA")
        else:
            root = catalog.example_robot_data_root()
            path = root / "example-robot-data" / "robots" / entry.urdf
            name, source, xml = spec_str, str(path), read_urdf(path)
            dirs.append(str(root))
        default_lock = entry.locked_joints
    else:
        path = Path(spec_str).expanduser()
        if not path.is_file():
            raise RobotNotFound(
                f"unknown robot '{spec_str}': not a URDF file, and not a known name; "
                f"known: {', '.join(catalog.known_robot_names())}"
            )
        name, source, xml = path.stem, str(path), read_urdf(path)
        dirs.extend(str(p) for p in path.resolve().parents)
        try:
            dirs.append(str(catalog.example_robot_data_root()))
        except MissingDependency:  # meshes of example-robot-data simply stay unresolved
            pass
        default_lock = gripper_joints(xml.xml)
    locked: dict[str, float | None]
    if locked_joints is None:
        locked = dict(default_lock)
        for joint in unlocked_joints:
            if joint not in locked:
                raise UnknownJoint(
                    f"cannot unlock '{joint}': it is not locked by default; locked by default: {sorted(default_lock)}"
                )
            del locked[joint]
    elif isinstance(locked_joints, Mapping):
        bad = {k: v for k, v in locked_joints.items() if not is_real_number(v)}
        if bad:
            raise InvalidArgument(f"lock values must be numbers [rad or m], got {bad}")
        locked = {str(k): float(v) for k, v in locked_joints.items()}
    elif isinstance(locked_joints, str):
        raise InvalidArgument(f"locked_joints must be a list of names or a mapping, got the string {locked_joints!r}")
    else:
        locked = {str(k): None for k in locked_joints}
    return _build(name, source, xml, locked, dirs)
