"""Per-joint tracking and effort metrics of a run."""

from __future__ import annotations

import dataclasses

import numpy as np

from .results import SimulationResult

__all__ = ["TrackingMetrics", "tracking_metrics"]


@dataclasses.dataclass(frozen=True)
class TrackingMetrics:
    """Per-joint figures of one run (arrays of size nv, in joint units).

    Attributes:
        max_abs_position_error: [rad or m].
        max_abs_velocity_error: [rad/s or m/s].
        rms_position_error: [rad or m].
        final_position_error: error at the last tick (signed) [rad or m].
        max_abs_torque: [N m or N].
        torque_total_variation: sum over ticks of ``|u[k+1] - u[k]|`` [N m or N], the
            chattering measure.
        saturated_fraction: fraction of ticks at the effort limit.
    """

    max_abs_position_error: np.ndarray
    max_abs_velocity_error: np.ndarray
    rms_position_error: np.ndarray
    final_position_error: np.ndarray
    max_abs_torque: np.ndarray
    torque_total_variation: np.ndarray
    saturated_fraction: np.ndarray

    def as_dict(self) -> dict[str, list[float]]:
        """Plain lists, one entry per joint (for JSON)."""
        return {field.name: getattr(self, field.name).tolist() for field in dataclasses.fields(self)}


def tracking_metrics(result: SimulationResult, *, start: float = 0.0, stop: float | None = None) -> TrackingMetrics:
    """Metrics of ``result`` over ticks with ``start <= t <= stop`` [s] (default: the whole run)."""
    stop = result.t[-1] if stop is None else stop
    window = (result.t >= start - 1e-12) & (result.t <= stop + 1e-12)
    position_error = result.position_error[window]
    velocity_error = result.velocity_error[window]
    tau = result.tau[window]
    return TrackingMetrics(
        max_abs_position_error=np.abs(position_error).max(axis=0),
        max_abs_velocity_error=np.abs(velocity_error).max(axis=0),
        rms_position_error=np.sqrt(np.mean(position_error**2, axis=0)),
        final_position_error=position_error[-1],
        max_abs_torque=np.abs(tau).max(axis=0),
        torque_total_variation=np.abs(np.diff(tau, axis=0)).sum(axis=0),
        saturated_fraction=result.saturated[window].mean(axis=0),
    )
