"""Validation: how well a model predicts the torque of a move it was not identified on.

Per joint, on the samples where the joint moves (``|v_j|`` above the estimation's threshold: at
rest the torque of dry friction is anything within its breakaway level, and no model of the
identified form predicts it), the RMS of ``measured - predicted`` as a share of the RMS of the
measured torque on the same samples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..robot import Robot
from .estimate import IdentificationData, data_regressor

__all__ = ["Validation", "predicted_torque", "prediction_error", "validate"]


class Validation(NamedTuple):
    """Torque prediction on a held-out move.

    Attributes:
        joint_names: the joints.
        nominal: per joint, the nominal model's relative RMS error (share, 0.01 = 1 %).
        identified: the identified model's.
        samples: per joint, how many samples it moved on.
    """

    joint_names: tuple[str, ...]
    nominal: np.ndarray
    identified: np.ndarray
    samples: np.ndarray

    def as_dict(self) -> dict:
        """Plain data for the model file."""
        return {
            "nominal_error": self.nominal.tolist(),
            "identified_error": self.identified.tolist(),
            "samples": self.samples.tolist(),
        }

    def lines(self) -> list[str]:
        """One line per joint: the two errors in %."""
        return [
            f"{name}: nominal {100 * n:.2f} %, identified {100 * i:.2f} % of its RMS torque ({s} samples)"
            for name, n, i, s in zip(self.joint_names, self.nominal, self.identified, self.samples, strict=True)
        ]


def predicted_torque(robot: Robot, theta: np.ndarray, data: IdentificationData) -> np.ndarray:
    """The torque the full parameter vector ``theta`` predicts at the data's states ``(samples, nv)``."""
    return data_regressor(robot, data) @ theta


def prediction_error(measured: np.ndarray, predicted: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """Per joint, ``rms(measured - predicted) / rms(measured)`` over the samples where ``moving``."""
    out = np.full(measured.shape[1], np.nan)
    for j in range(measured.shape[1]):
        rows = moving[:, j]
        if rows.any():
            scale = np.sqrt(np.mean(measured[rows, j] ** 2))
            out[j] = np.sqrt(np.mean((measured[rows, j] - predicted[rows, j]) ** 2)) / max(scale, 1e-300)
    return out


def validate(robot: Robot, nominal: np.ndarray, identified: np.ndarray, data: IdentificationData) -> Validation:
    """The prediction errors of two full parameter vectors on the held-out ``data``."""
    measured = data.torque
    return Validation(
        robot.joint_names,
        prediction_error(measured, predicted_torque(robot, nominal, data), data.rows),
        prediction_error(measured, predicted_torque(robot, identified, data), data.rows),
        data.rows.sum(axis=0),
    )
