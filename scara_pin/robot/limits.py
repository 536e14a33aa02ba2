"""The effort and velocity limits the defaults derive from: the URDF's, or sensible ones where those are placeholders.

See :meth:`Robot.working_limits` for the two tests and the constants below for their thresholds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .joints import JointKind
from .values import read_only

if TYPE_CHECKING:
    from .model import Robot

__all__ = [
    "LARGE_EFFORT",
    "PLAUSIBLE_ACCELERATION",
    "PLAUSIBLE_VELOCITY",
    "SENSIBLE_ACCELERATION",
    "SENSIBLE_VELOCITY",
    "WorkingLimits",
]

PLAUSIBLE_ACCELERATION = 1e6
"""Above this acceleration [rad/s^2 or m/s^2] of a joint's own inertia, an effort limit is taken as a placeholder."""

LARGE_EFFORT = 1000.0
"""An effort limit [N m or N] this large is taken as a placeholder if it would still accelerate its joint past
:data:`SENSIBLE_ACCELERATION`."""

SENSIBLE_ACCELERATION = 1e4
"""The acceleration [rad/s^2 or m/s^2] a placeholder effort limit is replaced by (about a real wrist's)."""

PLAUSIBLE_VELOCITY = 100.0
"""Above this joint speed [rad/s] (a tenth of it in m/s) a velocity limit is taken as a placeholder."""

SENSIBLE_VELOCITY = 10.0
"""The speed [rad/s] (a tenth of it in m/s) a placeholder velocity limit is replaced by."""


class WorkingLimits(NamedTuple):
    """The limits the defaults derive from (see :meth:`Robot.working_limits`).

    Attributes:
        effort: per joint [N m or N].
        velocity: per joint [rad/s or m/s].
        findings: one line per kind of limit replaced.
    """

    effort: np.ndarray
    velocity: np.ndarray
    findings: tuple[str, ...]


def working_limits(robot: Robot) -> WorkingLimits:
    """The working limits of ``robot`` (see :meth:`Robot.working_limits`)."""
    effort, velocity = np.array(robot.effort_limit), np.array(robot.velocity_limit)
    prismatic = np.array([k is JointKind.PRISMATIC for k in robot.joint_kinds])
    unit = np.where(prismatic, 0.1, 1.0)  # m/s for rad/s
    findings = []
    q = robot.configuration(robot.neutral_coordinates())
    try:
        mobility = np.diag(np.linalg.inv(robot.mass_matrix(q)))
    except np.linalg.LinAlgError:  # singular dynamics: completeness() says so
        mobility = np.zeros(robot.nv)
    with np.errstate(all="ignore"):
        acceleration = effort * mobility
    implausible = (
        np.isfinite(effort)
        & np.isfinite(acceleration)
        & ((acceleration > PLAUSIBLE_ACCELERATION) | ((effort > LARGE_EFFORT) & (acceleration > SENSIBLE_ACCELERATION)))
    )
    if implausible.any():
        sensible = SENSIBLE_ACCELERATION / mobility + 2.0 * np.abs(robot.gravity(q))
        names = [robot.joint_names[i] for i in np.flatnonzero(implausible)]
        findings.append(
            f"effort limits of {names} ({_listing(effort[implausible])}) would accelerate their joints at "
            f"{_listing(acceleration[implausible])} rad/s^2, far above what a motor gives its links "
            f"(placeholders?): the default move, gains and realistic plant use {_listing(sensible[implausible])}"
            " instead"
        )
        effort = np.where(implausible, sensible, effort)
    fast = np.isfinite(velocity) & (velocity > PLAUSIBLE_VELOCITY * unit)
    if fast.any():
        names = [robot.joint_names[i] for i in np.flatnonzero(fast)]
        findings.append(
            f"velocity limits of {names} ({_listing(velocity[fast])}) are far above the "
            f"{PLAUSIBLE_VELOCITY:g} rad/s "
            f"({0.1 * PLAUSIBLE_VELOCITY:g} m/s) an arm joint reaches (placeholders?): the default move uses "
            f"{SENSIBLE_VELOCITY:g} rad/s ({0.1 * SENSIBLE_VELOCITY:g} m/s) instead"
        )
        velocity = np.where(fast, SENSIBLE_VELOCITY * unit, velocity)
    return WorkingLimits(read_only(effort), read_only(velocity), tuple(findings))


def _listing(values) -> str:
    return ", ".join(f"{x:.3g}" for x in values)
