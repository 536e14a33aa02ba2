"""Identification: find the arm's dynamic model from its own motion.

The steps, each a function a user can call alone:

* excite: :func:`design_excitation` (a :class:`FourierExcitation`, optimised for the condition
  number inside the limits);
* record: :func:`record` (or :func:`record_move` for the log alone) runs the move through the
  ordinary control loop on any driver, simulated or ROS 2; :func:`save_log` / :func:`load_log`
  keep the log;
* estimate: :func:`estimate_model` (filtering, base parameters, least squares, the physically
  consistent estimate);
* validate: :func:`validate` on a held-out move (:func:`estimate_model` does it when given one);
* save / load: :class:`ArmModel`, :func:`save_model`, :func:`load_model`, and :func:`apply_model`
  for the controller's :class:`~scara_pin.Robot`.

:func:`identify` chains the steps; :func:`estimate_payload` finds only the tool's load when the
arm's model is known.
"""

from ..robot import Friction
from .estimate import (
    IdentificationData,
    LeastSquares,
    MotionLog,
    ZeroPhaseFilter,
    check_excited,
    consistent_estimate,
    data_regressor,
    least_squares,
    prepare,
    pseudo_inertia,
)
from .excitation import ExcitationDesign, FourierExcitation, design_excitation, rest_projection
from .model import ArmModel, BodyInertial, apply_model, load_model, save_model
from .payload import PayloadEstimate, estimate_payload
from .regressor import BaseParameters, base_parameters, parameter_names, parameter_vector, regressor
from .validation import Validation, predicted_torque, prediction_error, validate
from .workflow import (
    IdentificationResult,
    Recording,
    estimate_model,
    identify,
    load_log,
    record,
    record_move,
    save_log,
)

__all__ = [
    "ArmModel",
    "BaseParameters",
    "BodyInertial",
    "ExcitationDesign",
    "FourierExcitation",
    "Friction",
    "IdentificationData",
    "IdentificationResult",
    "LeastSquares",
    "MotionLog",
    "PayloadEstimate",
    "Recording",
    "Validation",
    "ZeroPhaseFilter",
    "apply_model",
    "base_parameters",
    "check_excited",
    "consistent_estimate",
    "data_regressor",
    "design_excitation",
    "estimate_model",
    "estimate_payload",
    "identify",
    "least_squares",
    "load_log",
    "load_model",
    "parameter_names",
    "parameter_vector",
    "predicted_torque",
    "prediction_error",
    "prepare",
    "pseudo_inertia",
    "record",
    "record_move",
    "regressor",
    "rest_projection",
    "save_log",
    "save_model",
    "validate",
]
