"""The tool's load alone, with the arm's model known: what an integrator re-identifies after changing the gripper.

The load is a rigid body fixed to the tool frame (:meth:`scara_pin.Robot.tool_frame`), so it adds
its ten dynamic parameters to the tool's body and nothing else: with the arm's full parameters
``theta`` known (its model and friction), ``tau - Y theta = Y_tool M psi``, where ``Y_tool`` is
the regressor's ten columns of the body the tool frame is fixed to and ``M`` maps the load's
parameters ``psi`` in the tool frame into that body's joint frame (an exact linear map for a fixed
placement). The least-squares ``psi`` is taken on the directions the move excites; the others
(a planar arm feels neither its load's height nor its tilt) are named in
:attr:`PayloadEstimate.not_identified` and completed so that the load is a body that can exist:
an unexcited first moment puts the centre at the tool frame's origin along that axis; an
unexcited product of inertia (about the centre) is 0; an unexcited principal moment is the least
the triangle inequality allows with the excited ones (a planar arm's load: a flat body,
``Ixx = Iyy = Izz / 2``; none excited: a point mass).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg

from ..errors import NotIdentifiable
from ..robot import Friction, Robot
from ._threads import single_thread
from .estimate import MotionLog, ZeroPhaseFilter, data_regressor, prepare
from .model import BodyInertial
from .regressor import INERTIAL_KINDS, parameter_vector

__all__ = ["PayloadEstimate", "estimate_payload"]


class PayloadEstimate(NamedTuple):
    """The tool's load.

    Attributes:
        load: mass [kg], centre of mass [m] and inertia about it [kg m^2], in the tool frame.
        parameters: the ten dynamic parameters in the tool frame (Pinocchio's order).
        std: each parameter's standard deviation (0 for those not identified).
        not_identified: the parameters the move does not excite (left at the prior).
    """

    load: BodyInertial
    parameters: np.ndarray
    std: np.ndarray
    not_identified: tuple[str, ...]


def _tool_map(robot: Robot) -> tuple[int, np.ndarray]:
    """The tool's body index (0-based) and ``M``: tool-frame load parameters to that body's joint frame."""
    frame = robot.model.frames[robot.tool_frame()]
    reference = pin.Inertia(1.0, np.zeros(3), np.eye(3))
    origin = frame.placement.act(reference).toDynamicParameters()
    base = reference.toDynamicParameters()
    matrix = np.empty((10, 10))
    for i in range(10):
        shifted = base.copy()
        shifted[i] += 1.0
        matrix[:, i] = frame.placement.act(pin.Inertia.FromDynamicParameters(shifted)).toDynamicParameters() - origin
    return frame.parentJoint - 1, matrix


def estimate_payload(
    robot: Robot,
    log: MotionLog,
    *,
    friction: Friction | None = None,
    filter: ZeroPhaseFilter | None = None,
    velocity_threshold: float = 0.1,
    decimation: int = 5,
    guard: float = 0.0,
    tolerance: float = 1e-4,
) -> PayloadEstimate:
    """The load at ``robot``'s tool from a move, ``robot`` being the arm's known model without it.

    Args:
        robot: the arm's model (e.g. :func:`~scara_pin.identification.apply_model` of an identified one).
        log: the move with the load.
        friction: the arm's friction (default the model's own, :attr:`~scara_pin.Robot.friction`).
        filter: as for :func:`~scara_pin.identification.prepare`.
        velocity_threshold: as for :func:`~scara_pin.identification.prepare`.
        decimation: as for :func:`~scara_pin.identification.prepare`.
        guard: as for :func:`~scara_pin.identification.prepare`; none by default: a load is
            re-identified from a short move whose reversals the filter's reach would leave
            nothing of (the 2 s moves of the tests), and its ten parameters are fitted against
            the model's known friction, where a full identification fits the friction itself.
        tolerance: relative rank threshold below which a load parameter counts as not excited.

    Raises:
        InvalidLog: a bad log.
        NotIdentifiable: the move excites not even the load's mass.
    """
    data = prepare(robot, log, filter=filter, velocity_threshold=velocity_threshold, decimation=decimation, guard=guard)
    theta = parameter_vector(robot, friction)
    body, tool_map = _tool_map(robot)
    with single_thread():
        full = data_regressor(robot, data)
        residual = (data.torque - full @ theta)[data.rows]
        matrix = (full[..., 10 * body : 10 * body + 10] @ tool_map)[data.rows]
        norms = np.linalg.norm(matrix, axis=0)
        scale = np.where(norms > 0, norms, 1.0)
        _, r, pivots = scipy.linalg.qr(matrix / scale, mode="economic", pivoting=True)
        diagonal = np.abs(np.diag(r))
        rank = int(np.sum(diagonal > tolerance * diagonal[0])) if diagonal[0] > 0 else 0
        excited = np.sort(pivots[:rank])
        if 0 not in excited:
            raise NotIdentifiable("the move does not excite the load's mass (did the joints move?)")
        values = np.zeros(10)
        solution, *_ = np.linalg.lstsq(matrix[:, excited], residual, rcond=None)
        values[excited] = solution
        rest = residual - matrix[:, excited] @ solution
        dof = max(rest.size - excited.size, 1)
        covariance = float(rest @ rest) / dof * np.linalg.pinv(matrix[:, excited].T @ matrix[:, excited])
    std = np.zeros(10)
    std[excited] = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    missing = tuple(INERTIAL_KINDS[i] for i in range(10) if i not in set(excited.tolist()))
    load = _completed(BodyInertial.from_parameters(values), set(missing))
    return PayloadEstimate(load, load.parameters(), std, missing)


# The rotational parameters' entries in the 3 x 3 inertia, in INERTIAL_KINDS' order.
_ENTRIES = {"Ixx": (0, 0), "Ixy": (0, 1), "Iyy": (1, 1), "Ixz": (0, 2), "Iyz": (1, 2), "Izz": (2, 2)}


def _completed(load: BodyInertial, missing: set[str]) -> BodyInertial:
    """``load`` with its unexcited inertia entries (about the centre) set as the module docstring says."""
    if load.mass <= 0:
        return load
    inertia = np.array(load.inertia)
    for name, (row, column) in _ENTRIES.items():
        if name in missing and row != column:
            inertia[row, column] = inertia[column, row] = 0.0
    diagonal = np.maximum(np.diag(inertia), 0.0)  # a noisy excited moment below zero is no moment
    unexcited = [i for i, name in enumerate(("Ixx", "Iyy", "Izz")) if name in missing]
    excited = [i for i in range(3) if i not in unexcited]
    if len(unexcited) == 1:
        a, b = excited
        diagonal[unexcited[0]] = abs(diagonal[a] - diagonal[b])
    elif len(unexcited) == 2:
        diagonal[unexcited] = 0.5 * diagonal[excited[0]]
    elif len(unexcited) == 3:
        diagonal[:] = 0.0
    np.fill_diagonal(inertia, diagonal)
    return BodyInertial(load.mass, np.array(load.center), inertia)
