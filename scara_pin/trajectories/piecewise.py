"""Segments played one after the other: a path through waypoints."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ..errors import InvalidReference
from .base import Reference, Trajectory, _time, _times

__all__ = ["Piecewise"]


class Piecewise(Trajectory):
    """Trajectories played in turn; each must start where the previous one ends.

    Args:
        segments: one or more trajectories of the same joint count.
    """

    def __init__(self, segments: Sequence[Trajectory]) -> None:
        segments = list(segments)
        if not segments:
            raise InvalidReference("a piecewise trajectory needs at least one segment")
        for i, (before, after) in enumerate(itertools.pairwise(segments)):
            if before.nv != after.nv or not np.allclose(before.goal, after.start, atol=1e-12):
                raise InvalidReference(f"segment {i + 1} does not start where segment {i} ends")
        super().__init__(segments[0].start, segments[-1].goal)
        self.segments = tuple(segments)
        self._offsets = np.concatenate([[0.0], np.cumsum([s.duration for s in segments])])

    @property
    def duration(self) -> float:
        """Sum of the segments' durations [s]."""
        return float(self._offsets[-1])

    def sample(self, t: float) -> Reference:
        """The reference at time ``t`` [s], from the segment that holds it (the next one at a joint)."""
        t = _time(t)
        index = min(max(int(np.searchsorted(self._offsets, t, side="right")) - 1, 0), len(self.segments) - 1)
        return self.segments[index].sample(t - self._offsets[index])

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s]."""
        times = _times(times)
        which = np.clip(np.searchsorted(self._offsets, times, side="right") - 1, 0, len(self.segments) - 1)
        q, v, a = (np.empty((times.size, self.nv)) for _ in range(3))
        for index, segment in enumerate(self.segments):
            mask = which == index
            if mask.any():
                part = segment.sample_many(times[mask] - self._offsets[index])
                q[mask], v[mask], a[mask] = part
        return Reference(q, v, a)
