"""What a robot model lacks for a simulation, a torque law or a default move: :meth:`Robot.completeness`.

A finding (:class:`ModelProblem`) names the link or joint, says what is wrong and what it blocks
(:class:`Requirement`). Only inertials no body has (a negative mass or principal moment, a
triangle inequality broken by more than :data:`TRIANGLE_SHORTFALL`) are refused at load
(:func:`refuse_impossible_inertials`); everything else is reported and left to the caller.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import InvalidURDF
from .joints import JointKind

if TYPE_CHECKING:
    from .model import Robot

__all__ = ["ALL_REQUIREMENTS", "LinkInertial", "ModelProblem", "Requirement"]


class Requirement(enum.Enum):
    """What a finding of :meth:`Robot.completeness` stands in the way of."""

    DYNAMICS = "dynamics"
    """Forward dynamics would be singular: nothing that moves with a joint has mass or inertia."""
    EFFORT = "effort"
    """A torque law needs a finite effort limit > 0 to clamp its command."""
    VELOCITY = "velocity"
    """A default move needs a finite velocity limit > 0."""
    POSITION = "position"
    """A default move and the limit watch need ``lower < upper`` on bounded joints."""
    NONE = "none"
    """Nothing is blocked: a warning (a link without inertial, an unphysical inertia ...)."""


ALL_REQUIREMENTS = (Requirement.DYNAMICS, Requirement.EFFORT, Requirement.VELOCITY, Requirement.POSITION)
"""Everything a default scenario (reference, gains, simulation) needs."""


class ModelProblem(NamedTuple):
    """One finding of :meth:`Robot.completeness`.

    Attributes:
        item: the link or joint concerned.
        message: what is wrong.
        requirement: what it blocks (:attr:`Requirement.NONE` for a warning).
    """

    item: str
    message: str
    requirement: Requirement

    @property
    def blocking(self) -> bool:
        """True if the finding blocks something (it is not only a warning)."""
        return self.requirement is not Requirement.NONE


class LinkInertial(NamedTuple):
    """A URDF link's ``<inertial>`` as written (``None`` mass: the link has none).

    Attributes:
        mass: [kg], or None without ``<inertial>``.
        inertia: 3 x 3 rotational inertia about the centre of mass [kg m^2], or None.
        has_geometry: the link has visual or collision geometry (a body, not just a frame).
    """

    mass: float | None
    inertia: np.ndarray | None
    has_geometry: bool = False


def completeness(
    robot: Robot, missing_limits: Mapping[str, tuple[str, ...]], link_inertials: Mapping[str, LinkInertial]
) -> list[ModelProblem]:
    """The findings of :meth:`Robot.completeness` (see there).

    Args:
        robot: the model checked.
        missing_limits: per joint, the ``<limit>`` parts the URDF leaves out (``"<limit>"``, ``"effort"`` ...).
        link_inertials: per URDF link, its inertial as written.
    """
    problems = []
    effort, velocity = robot.effort_limit, robot.velocity_limit
    lower, upper = robot.position_lower, robot.position_upper
    for i, name in enumerate(robot.joint_names):
        lacking = missing_limits.get(name, ())
        bounded = robot.joint_kinds[i] is not JointKind.CONTINUOUS
        if "<limit>" in lacking:
            needs = [Requirement.EFFORT, Requirement.VELOCITY] + ([Requirement.POSITION] if bounded else [])
            for requirement in needs:
                problems.append(ModelProblem(name, f"no <limit> element ({requirement.value} missing)", requirement))
            continue
        for requirement, limits in ((Requirement.EFFORT, effort), (Requirement.VELOCITY, velocity)):
            label = requirement.value
            if label in lacking:
                problems.append(ModelProblem(name, f"<limit> has no {label} attribute", requirement))
            elif not 0 < limits[i] < math.inf:
                problems.append(
                    ModelProblem(name, f"{label} limit is {limits[i]:g}; it must be finite and > 0", requirement)
                )
        if bounded and not lower[i] < upper[i]:
            problems.append(
                ModelProblem(
                    name,
                    f"position limits [{lower[i]:g}, {upper[i]:g}]: lower must be < upper",
                    Requirement.POSITION,
                )
            )
    problems.extend(singular_joints(robot))
    moving = moving_links(robot.model)
    for link, inertial in link_inertials.items():
        if link not in moving:
            continue
        problems.extend(ModelProblem(link, message, Requirement.NONE) for message in inertial_findings(inertial))
    return problems


def singular_joints(robot: Robot) -> list[ModelProblem]:
    """Joints whose subtree carries no mass or inertia along their axis (``H_ii = 0``)."""
    model, data = robot.model, robot.model.createData()
    q = robot.configuration(np.clip(np.zeros(robot.nv), robot.position_lower, robot.position_upper))
    diagonal = np.diag(pin.crba(model, data, q))
    children = {
        model.frames[f].parentJoint: model.frames[f].name
        for f in range(len(model.frames))
        if model.frames[f].type == pin.FrameType.BODY
    }
    scale = max(float(np.abs(diagonal).max(initial=0.0)), 1.0)
    return [
        ModelProblem(
            robot.joint_names[i],
            f"nothing of mass or inertia moves with it (link '{children.get(i + 1, '?')}' and below): "
            "its forward dynamics would be singular",
            Requirement.DYNAMICS,
        )
        for i in range(robot.nv)
        if not diagonal[i] > 1e-12 * scale
    ]


TRIANGLE_SHORTFALL = 0.2
"""Largest share of ``I3`` by which ``I1 + I2`` may fall short of it before a link is refused at load.

Every rigid body has ``I1 + I2 >= I3``. A small shortfall is warned about only: published files
carry it (pybullet's xArm 6 falls 13.5 % short on link3; no arm of the catalog does) and ``H``
stays positive definite. A larger one is not a body's inertia, whatever made it."""


def refuse_impossible_inertials(source: str, model: pin.Model, inertials: Mapping[str, LinkInertial]) -> None:
    """Refuse a moving link whose mass is negative, or whose rotational inertia no body has.

    A negative mass or principal moment has no physical meaning and can make ``H(q)`` indefinite
    (forward dynamics then accelerates against the applied torque); principal moments that break
    the triangle inequality by more than :data:`TRIANGLE_SHORTFALL` are no rigid body's either.
    A smaller breach is a warning (:meth:`Robot.completeness`).
    """
    moving = moving_links(model)
    for link, inertial in inertials.items():
        if link not in moving or inertial.mass is None:
            continue
        if inertial.mass < 0:
            raise InvalidURDF(f"{source}: link '{link}' has a negative mass {inertial.mass:g} kg; masses must be >= 0")
        if inertial.inertia is None or inertial.mass == 0:
            continue
        moments = np.linalg.eigvalsh(0.5 * (inertial.inertia + inertial.inertia.T))
        if moments.min() < -1e-12 * max(float(np.abs(moments).max()), 1e-300):
            raise InvalidURDF(
                f"{source}: link '{link}': rotational inertia is not positive (semi-)definite, principal moments "
                f"{moments.round(12).tolist()} kg m^2; a body's moments are >= 0"
            )
        pair = moments[0] + moments[1]
        if pair < (1 - TRIANGLE_SHORTFALL) * moments[2]:
            raise InvalidURDF(
                f"{source}: link '{link}': principal moments {moments.round(12).tolist()} kg m^2 break the triangle "
                f"inequality: I1 + I2 = {pair:.4g} is {1 - pair / moments[2]:.0%} "
                f"short of I3 = {moments[2]:.4g} (a body has I1 + I2 >= I3; at most {TRIANGLE_SHORTFALL:.0%} short is "
                "accepted, with a warning)"
            )


def inertial_findings(inertial: LinkInertial) -> list[str]:
    """What is unphysical or missing in one link's inertial."""
    # A link without geometry and without mass is a frame (tool0, a TCP): nothing to report.
    if inertial.mass is None:
        return ["link has geometry but no inertial (carried as massless)"] if inertial.has_geometry else []
    findings = []
    if inertial.mass < 0:
        findings.append(f"negative mass {inertial.mass:g} kg")
    elif inertial.mass == 0 and inertial.has_geometry:
        findings.append("link has geometry but zero mass (carried as massless)")
    if inertial.inertia is not None and inertial.mass != 0:
        moments = np.linalg.eigvalsh(0.5 * (inertial.inertia + inertial.inertia.T))
        scale = max(float(np.abs(moments).max()), 1e-300)
        if moments.min() < -1e-12 * scale:
            findings.append(
                f"rotational inertia is not positive definite (principal moments {moments.round(12).tolist()})"
            )
        elif moments[0] + moments[1] < moments[2] * (1 - 1e-9):
            findings.append(
                f"principal moments {moments.round(12).tolist()} break the triangle inequality (I1 + I2 >= I3)"
            )
    return findings


def moving_links(model: pin.Model) -> set[str]:
    """URDF link (body frame) names that move with at least one joint of ``model``."""
    moving = set()
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint > 0:
            moving.add(frame.name)
    return moving
