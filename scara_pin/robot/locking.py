"""Which joints are locked: the gripper rules for a URDF, and the configuration locked joints are held at.

:func:`gripper_joints` finds a URDF's gripper (mimic joints, parallel fingers, joints named like a
finger); :func:`lock_plan` turns ``{joint: value}`` into what :func:`pinocchio.buildReducedModel` takes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument, UnknownJoint

__all__ = ["gripper_joints"]


def lock_plan(model: pin.Model, locked: Mapping[str, float | None]) -> tuple[list[int], np.ndarray]:
    """Joint ids to lock and the full configuration they are held at (None: zero, clipped)."""
    movable = [model.names[i] for i in range(1, model.njoints)]
    q = pin.neutral(model)
    q = np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)
    ids = []
    for name, value in locked.items():
        if not model.existJointName(name):
            raise UnknownJoint(f"cannot lock unknown joint '{name}'; joints are {movable}")
        joint_id = model.getJointId(name)
        joint = model.joints[joint_id]
        ids.append(joint_id)
        if value is None:
            continue
        if not math.isfinite(float(value)):
            raise InvalidArgument(f"lock value of joint '{name}' must be finite, got {value!r}")
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
            if lo < hi and not lo <= value <= hi:
                raise InvalidArgument(f"lock value {value} of joint '{name}' is outside its limits [{lo}, {hi}]")
            q[joint.idx_q] = value
    return sorted(ids), q


_GRIPPER_WORDS = ("finger", "gripper", "jaw")


def gripper_joints(urdf_xml: str) -> dict[str, float]:
    """The joints of a gripper, and the value each is locked at, by this rule.

    1. ``<mimic>`` joints and the joints they mimic (their drivers). The driver is held at 0
       moved into its limits, each mimic joint at ``multiplier * driver + offset``: consistent
       with the coupling, which the plant does not model (Pinocchio's own mimic joints would add
       no coordinate; locking keeps every coordinate a real, independent joint).
    2. Movable joints with no movable joint below them (leaves) where two or more such leaves hang
       below the same movable joint: the fingers of a parallel gripper beyond the last wrist joint.
    3. Movable leaves whose name contains "finger", "gripper" or "jaw" (single-finger grippers).

    Joints of rules 2 and 3 are held at 0 moved into their limits.
    """
    import lxml.etree as etree

    root = etree.fromstring(urdf_xml.encode("utf-8"))
    joints = {j.get("name"): j for j in root.findall("joint")}
    movable = {name for name, j in joints.items() if j.get("type") in ("revolute", "prismatic", "continuous")}
    parent_joint = {}  # child link -> joint
    for name, joint in joints.items():
        parent_joint[joint.find("child").get("link")] = name

    def limits(name: str) -> tuple[float, float]:
        limit = joints[name].find("limit")
        if joints[name].get("type") == "continuous" or limit is None:
            return -math.inf, math.inf
        lower, upper = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
        return (lower, upper) if lower < upper else (-math.inf, math.inf)

    def held(name: str, value: float) -> float:
        lower, upper = limits(name)
        return float(min(max(value, lower), upper))

    def movable_ancestor(name: str) -> str | None:
        link = joints[name].find("parent").get("link")
        while link in parent_joint:
            above = parent_joint[link]
            if above in movable:
                return above
            link = joints[above].find("parent").get("link")
        return None

    locked: dict[str, float] = {}
    for name in sorted(movable):
        mimic = joints[name].find("mimic")
        if mimic is None or mimic.get("joint") not in movable:
            continue
        driver = mimic.get("joint")
        locked.setdefault(driver, held(driver, 0.0))
        multiplier, offset = float(mimic.get("multiplier", 1.0)), float(mimic.get("offset", 0.0))
        locked[name] = held(name, multiplier * locked[driver] + offset)
    has_movable_child = {movable_ancestor(name) for name in movable}
    leaves = [name for name in movable if name not in has_movable_child]
    below: dict[str | None, list[str]] = {}
    for name in leaves:
        below.setdefault(movable_ancestor(name), []).append(name)
    for wrist, fingers in below.items():
        if len(fingers) >= 2 and wrist is not None:
            for name in fingers:
                locked.setdefault(name, held(name, 0.0))
    for name in leaves:
        if any(word in name.lower() for word in _GRIPPER_WORDS):
            locked.setdefault(name, held(name, 0.0))
    return locked
