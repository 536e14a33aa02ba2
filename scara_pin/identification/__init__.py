"""Identification: find the arm's dynamic model from its own motion.

Excite (:func:`design_excitation`, a :class:`FourierExcitation`), record the move through the
ordinary control loop (:func:`record_move`), estimate (:func:`estimate_model`: filtering, base
parameters, least squares, the physically consistent estimate), validate on a held-out move
(:func:`validate`), and keep the result as data (:class:`ArmModel`, :func:`save_model`,
:func:`load_model`, :func:`apply_model`). :func:`identify` chains the steps; :func:`estimate_payload`
finds only the tool's load when the arm's model is known.
"""

from ..robot import Friction
from .estimate import (
    IdentificationData,
    LeastSquares,
    MotionLog,
    ZeroPhaseFilter,
    check_excited,
    consistent_estimate,
    least_squares,
    prepare,
    pseudo_inertia,
)
from .excitation import ExcitationDesign, FourierExcitation, design_excitation, rest_projection
from .model import ArmModel, BodyInertial, apply_model, load_model, save_model
from .payload import PayloadEstimate, estimate_payload
from .regressor import BaseParameters, base_parameters, parameter_names, parameter_vector, regressor
from .validation import Validation, predicted_torque, prediction_error, validate
from .workflow import IdentificationResult, estimate_model, identify, record_move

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
    "Validation",
    "ZeroPhaseFilter",
    "apply_model",
    "base_parameters",
    "check_excited",
    "consistent_estimate",
    "design_excitation",
    "estimate_model",
    "estimate_payload",
    "identify",
    "least_squares",
    "load_model",
    "parameter_names",
    "parameter_vector",
    "predicted_torque",
    "prediction_error",
    "prepare",
    "pseudo_inertia",
    "record_move",
    "regressor",
    "rest_projection",
    "save_model",
    "validate",
]
