"""A geometric joint path ``q(u)``, ``u`` in [0, 1], and a trajectory that runs along it.

A path knows where the joints go, not when; a time law ``u(t)`` (a one-joint
:class:`~scara_pin.trajectories.base.Trajectory` from 0 to 1: LSPB, quintic, jerk-limited, or a
time-optimal profile) says when. The joint reference is the chain rule:
``q = q(u)``, ``v = q'(u) u'``, ``a = q''(u) u'^2 + q'(u) u''``.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InvalidReference
from .base import Reference, Trajectory, _time, _times

__all__ = ["JointPath", "PathTrajectory"]


class JointPath:
    """A joint path through knots ``q_k`` at ``u_k`` (0 = u_0 < ... < u_K = 1), interpolated by a cubic spline.

    Two knots make a straight line in joint space (the spline of two points is linear).

    Args:
        u: knot parameters, increasing from 0 to 1.
        q: joint coordinates at the knots, (len(u), nv) [rad or m].
    """

    def __init__(self, u, q) -> None:
        u = np.asarray(u, dtype=float).copy()
        q = np.asarray(q, dtype=float).copy()
        if u.ndim != 1 or u.size < 2 or q.shape[0] != u.size or q.ndim != 2:
            raise InvalidReference(f"a joint path needs >= 2 knots and one joint vector per knot, got {q.shape}")
        if not (u[0] == 0.0 and u[-1] == 1.0 and np.all(np.diff(u) > 0)):
            raise InvalidReference("a joint path's knots must increase from 0 to 1")
        if not np.all(np.isfinite(q)):
            raise InvalidReference("a joint path's knots must be finite")
        self.u = u
        self.q = q
        self.u.flags.writeable = False
        self.q.flags.writeable = False
        self._spline = CubicSpline(u, q, axis=0, bc_type="not-a-knot")

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    def __call__(self, u, order: int = 0) -> np.ndarray:
        """``q(u)`` (``order`` 0), ``q'(u)`` (1) or ``q''(u)`` (2), for ``u`` clipped to [0, 1]."""
        return self._spline(np.clip(u, 0.0, 1.0), order)


class PathTrajectory(Trajectory):
    """Joints along ``path`` at the pace of ``law``.

    Args:
        path: the joint path.
        law: a one-joint trajectory from ``[0]`` to ``[1]``: the path parameter over time.
    """

    def __init__(self, path: JointPath, law: Trajectory) -> None:
        if law.nv != 1 or law.start[0] != 0.0 or abs(law.goal[0] - 1.0) > 1e-12:
            raise InvalidReference("a path's time law must be one coordinate going from 0 to 1")
        super().__init__(path(0.0), path(1.0))
        self.path = path
        self.law = law

    @property
    def duration(self) -> float:
        """The time law's duration [s]."""
        return self.law.duration

    def sample(self, t: float) -> Reference:
        """The reference at time ``t`` [s]."""
        ref = self.sample_many(np.array([_time(t)]))
        return Reference(ref.q[0], ref.v[0], ref.a[0])

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s], (len(times), nv) each."""
        times = _times(times)
        law = self.law.sample_many(times)
        u, du, ddu = law.q[:, :1], law.v[:, :1], law.a[:, :1]
        flat = u[:, 0]
        dq, ddq = self.path(flat, 1), self.path(flat, 2)
        return Reference(self.path(flat), dq * du, ddq * du**2 + dq * ddu)
