"""Identification as a workflow: excite, record, estimate, validate.

The excitation is a move like any other: :func:`record_move` runs it through the ordinary
:class:`~scara_pin.loop.ControlLoop` (guards on) against a :class:`~scara_pin.loop.SimulatedDriver`
and keeps the log; :func:`estimate_model` is then a pure computation on that log, and
:func:`identify` chains the steps.

The torque in the log: the controller's logged ``tau`` is the commanded torque at each tick; the
plant's delay and actuator lag make the torque that acts differ (one tick of delay and a 1 ms lag
shift it by about 1.5 ms). :class:`~scara_pin.loop.SimulatedDriver` records, per period, the mean
torque the rigid body felt (``applied_torque``, what a drive's current sensor reports), and the
log's torque at tick ``k`` is the mean of the periods on either side of it, ``(applied[k-1] +
applied[k]) / 2``: the central second difference of the positions at ``k`` spans those two
periods. ``torque="commanded"`` takes the commanded torque instead (the bias that costs is
measured in ``scripts/identify_benchmark.py``).
"""

from __future__ import annotations

import time
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..controllers.computed_torque import ComputedTorqueController
from ..errors import InvalidArgument, InvalidLog
from ..loop import ControlLoop, Driver, SimulatedDriver
from ..plant import Plant
from ..results import SimulationResult
from ..robot import Friction, Robot
from ..trajectories import Trajectory
from ._threads import single_thread
from .estimate import (
    IdentificationData,
    LeastSquares,
    MotionLog,
    ZeroPhaseFilter,
    base_system,
    check_excited,
    consistent_estimate,
    full_system,
    least_squares,
    prepare,
)
from .excitation import ExcitationDesign, design_excitation
from .model import ArmModel
from .regressor import BaseParameters, base_parameters, parameter_vector
from .validation import Validation, predicted_torque, validate

__all__ = [
    "IdentificationResult",
    "Recording",
    "estimate_model",
    "identify",
    "load_log",
    "record",
    "record_move",
    "save_log",
]


class Recording(NamedTuple):
    """A move recorded through the control loop.

    Attributes:
        log: what identification reads (:class:`~scara_pin.identification.estimate.MotionLog`).
        result: the loop's full result (the ordinary :class:`~scara_pin.results.SimulationResult`).
        torque_source: ``"applied"`` (the log's torque is what acted, from the driver's
            ``applied_torque``) or ``"commanded"`` (what the controller wrote: the choice, or a
            driver that measures no torque, as over ROS 2 today).
    """

    log: MotionLog
    result: SimulationResult
    torque_source: str


def record(
    robot: Robot,
    arm: Robot | Plant | Driver,
    trajectory: Trajectory,
    *,
    control_period: float = 1e-3,
    plant_substeps: int = 1,
    settle: float = 0.5,
    kp=2500.0,
    kd=100.0,
    torque: str = "applied",
    before_run: Callable[[ControlLoop], object] | None = None,
    **loop_options,
) -> Recording:
    """Run ``trajectory`` on the arm with computed torque on ``robot`` (the nominal model) and keep the log.

    The move goes through the ordinary :class:`~scara_pin.loop.ControlLoop` with its default
    guards, on any driver: a simulated plant (a Robot or :class:`~scara_pin.plant.Plant`, behind a
    :class:`~scara_pin.loop.SimulatedDriver` in lockstep) or a real one (the ROS 2 driver,
    :class:`scara_pin.ros.driver.RosDriver`, paced by its joint states).

    Args:
        robot: the controller's model.
        arm: a Robot (the ideal plant), a Plant, or a :class:`~scara_pin.loop.Driver` already at
            the move's start.
        trajectory: the move (it starts where the arm is, at rest).
        control_period: [s].
        plant_substeps: plant steps per period on a simulated arm (a Robot or Plant).
        settle: logged time after the move ends [s].
        kp: the computed-torque position gain [1/s^2] (stiff: the realistic plant's breakaway friction
            must not stall a joint long enough to trip the tracking guard).
        kd: its velocity gain [1/s].
        torque: ``"applied"`` (the torque the plant felt, see the module docstring; a driver
            without ``applied_torque`` gives the commanded one) or ``"commanded"``.
        before_run: called with the loop before it runs (a ROS node hooks its signals to
            :meth:`~scara_pin.loop.ControlLoop.stop`).
        loop_options: for :class:`~scara_pin.loop.ControlLoop` (``pacing``, ``estimator`` ...).

    Raises:
        InvalidArgument: an unknown torque choice, or the move tripped a guard (named); the
            loop's own errors.
    """
    if torque not in ("applied", "commanded"):
        raise InvalidArgument(f"torque must be 'applied' or 'commanded', got {torque!r}")
    if isinstance(arm, (Robot, Plant)):
        driver: Any = SimulatedDriver(
            arm, control_period=control_period, initial_position=trajectory.start, plant_substeps=plant_substeps
        )
    else:
        driver = arm
    controller = ComputedTorqueController(robot, kp=kp, kd=kd)
    loop_options.setdefault("check", False)
    loop = ControlLoop(
        controller, trajectory, driver, control_period=control_period, duration=trajectory.duration + settle,
        **loop_options,
    )  # fmt: skip
    if before_run is not None:
        before_run(loop)
    run = loop.run()
    if run.tripped:
        raise InvalidArgument(f"the move tripped a guard: {run.trips[0]}")
    result = run.result
    count = len(result.t)
    commanded = np.array(result.tau)
    applied_log = getattr(driver, "applied_torque", None)
    if torque == "applied" and applied_log is not None and len(applied_log) >= count:
        applied = np.array(applied_log[: count + 1])
        before = np.vstack([np.zeros((1, robot.nv)), applied[:-1]])
        acting, source = 0.5 * (before[:count] + applied[:count]), "applied"
    else:
        acting, source = commanded, "commanded"
    log = MotionLog(np.array(result.t), np.array(result.position), acting, commanded)
    return Recording(log, result, source)


def record_move(robot: Robot, arm: Robot | Plant | Driver, trajectory: Trajectory, **options) -> MotionLog:
    """The log of :func:`record` alone (same arguments)."""
    return record(robot, arm, trajectory, **options).log


def save_log(log: MotionLog, path: str | Path) -> Path:
    """Write ``log`` to a ``.npz`` file (``t``, ``position``, ``torque``, ``commanded``), complete or not at all.

    Raises:
        InvalidArgument: the path does not end in ``.npz``.
    """
    from ..files import StagedOutputs

    path = Path(path)
    if path.suffix != ".npz":
        raise InvalidArgument(f"a motion log file must end in .npz, got '{path}'")

    def write(temporary: str) -> None:
        with open(temporary, "wb") as handle:
            np.savez(
                handle,
                t=np.asarray(log.t),
                position=np.asarray(log.position),
                torque=np.asarray(log.torque),
                commanded=np.asarray(log.commanded),
            )

    with StagedOutputs() as outputs:
        outputs.stage(str(path), write)
    return path


def load_log(path: str | Path, nv: int | None = None) -> MotionLog:
    """Read a log :func:`save_log` wrote; with ``nv``, also check it (:meth:`MotionLog.check`).

    Raises:
        InvalidLog: the file cannot be read, lacks an array, or (with ``nv``) is not a usable log.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as arrays:
            missing = [name for name in MotionLog._fields if name not in arrays.files]
            if missing:
                raise InvalidLog(f"{path}: not a motion log (no {', '.join(missing)})")
            log = MotionLog(*(np.array(arrays[name], dtype=float) for name in MotionLog._fields))
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InvalidLog(f"{path}: cannot read it as a motion log: {' '.join(str(exc).split())}") from None
    if nv is not None:
        log.check(nv)
    return log


class IdentificationResult(NamedTuple):
    """What identification found.

    Attributes:
        model: the identified model (the physically consistent estimate's, when it ran).
        base: the base parameters.
        ordinary: ordinary least squares on the base parameters.
        weighted: weighted least squares (None if not asked).
        consistent: the physically consistent full parameters (None if not asked).
        data: the prepared excitation log.
        validation: the held-out prediction (None without a validation log).
        excitation: the excitation's design (None if the excitation was given).
        seconds: wall time of each step [s].
        held_out: the prepared held-out log the validation is of (None without one).
        held_out_nominal: the nominal model's torque on it, ``(samples, nv)`` [N m or N].
        held_out_identified: the identified model's.
    """

    model: ArmModel
    base: BaseParameters
    ordinary: LeastSquares
    weighted: LeastSquares | None
    consistent: np.ndarray | None
    data: IdentificationData
    validation: Validation | None
    excitation: ExcitationDesign | None
    seconds: dict[str, float]
    held_out: IdentificationData | None = None
    held_out_nominal: np.ndarray | None = None
    held_out_identified: np.ndarray | None = None

    @property
    def base_values(self) -> np.ndarray:
        """The base parameters of the model (the consistent estimate's, else the best least-squares fit)."""
        return self.base.from_full(self.model.parameters())


def _completed(base: BaseParameters, prior: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The full parameters nearest ``prior`` whose base parameters are ``values``."""
    matrix = base.matrix()
    correction, *_ = np.linalg.lstsq(matrix, values - matrix @ prior, rcond=None)
    return prior + correction


def estimate_model(
    robot: Robot,
    log: MotionLog,
    *,
    filter: ZeroPhaseFilter | None = None,
    velocity_threshold: float = 0.1,
    decimation: int = 5,
    guard: float | None = None,
    weighted: bool = True,
    consistent: bool = True,
    base: BaseParameters | None = None,
    validation_log: MotionLog | None = None,
) -> IdentificationResult:
    """The model of the arm that made ``log``: a pure computation on the log.

    Args:
        robot: the nominal model (its structure, and the prior where the data says nothing).
        log: the excitation's log.
        filter: see :func:`~scara_pin.identification.estimate.prepare`.
        velocity_threshold: see :func:`~scara_pin.identification.estimate.prepare`.
        decimation: see :func:`~scara_pin.identification.estimate.prepare`.
        guard: see :func:`~scara_pin.identification.estimate.prepare`.
        weighted: also fit by weighted least squares (and weight the consistent fit alike).
        consistent: the physically consistent estimate (needs ``pip install scara_pin[identify]``).
        base: the base parameters (default :func:`~scara_pin.identification.regressor.base_parameters`).
        validation_log: a held-out move to validate on.

    Raises:
        InvalidLog: a log that is not finite, truncated or not uniformly sampled.
        NotIdentifiable: the log does not excite some base parameters (named).
        MissingDependency: ``consistent`` without cvxpy.
    """
    seconds: dict[str, float] = {}
    started = time.perf_counter()
    base = base_parameters(robot) if base is None else base
    data = prepare(robot, log, filter=filter, velocity_threshold=velocity_threshold, decimation=decimation, guard=guard)
    with single_thread():
        matrix, torque, joint = base_system(base, robot, data)
        check_excited(matrix, [base.names[i] for i in base.independent])
        ordinary = least_squares(matrix, torque, joint, robot.nv)
        fit = least_squares(matrix, torque, joint, robot.nv, weighted=True) if weighted else None
    seconds["least_squares"] = time.perf_counter() - started
    prior = parameter_vector(robot, Friction.zero(robot.nv))
    full = None
    if consistent:
        started = time.perf_counter()
        with single_thread():
            full_matrix, _, _ = full_system(robot, data)
            full = consistent_estimate(
                robot, full_matrix, torque, joint, prior, weights=None if fit is None else fit.weights
            )
        seconds["consistent"] = time.perf_counter() - started
        theta = full
    else:
        theta = _completed(base, prior, (fit or ordinary).values)
    model = ArmModel.from_parameters(robot, theta)
    validation: Validation | None = None
    held_out: IdentificationData | None = None
    nominal_torque: np.ndarray | None = None
    identified_torque: np.ndarray | None = None
    if validation_log is not None:
        held_out = prepare(
            robot,
            validation_log,
            filter=data.filter,
            velocity_threshold=velocity_threshold,
            decimation=decimation,
            guard=0.0,  # every moving sample: the error a user of the model meets
        )
        nominal = parameter_vector(robot)
        validation = validate(robot, nominal, theta, held_out)
        nominal_torque = predicted_torque(robot, nominal, held_out)
        identified_torque = predicted_torque(robot, theta, held_out)
        model = ArmModel.from_parameters(robot, theta, validation=validation.as_dict())
    return IdentificationResult(
        model, base, ordinary, fit, full, data, validation, None, seconds, held_out, nominal_torque, identified_torque
    )


def identify(
    robot: Robot,
    plant: Robot | Plant,
    *,
    excitation: Trajectory | None = None,
    validation_move: Trajectory | None = None,
    control_period: float = 1e-3,
    torque: str = "applied",
    progress: Callable[[int, float], None] | None = None,
    design_options: dict | None = None,
    **estimate_options,
) -> IdentificationResult:
    """Identify ``plant``'s model: design (unless given) and record an excitation, estimate, validate.

    Args:
        robot: the nominal model (the controller's, the URDF's).
        plant: the arm.
        excitation: the move to identify on (default :func:`~scara_pin.identification.design_excitation`).
        validation_move: the held-out move (default an unoptimised Fourier move of another seed).
        control_period: [s].
        torque: which torque the log keeps (:func:`record_move`).
        progress: the excitation search's progress callback.
        design_options: keyword arguments for :func:`~scara_pin.identification.design_excitation`.
        **estimate_options: for :func:`estimate_model`.
    """
    seconds: dict[str, float] = {}
    design = None
    options: dict[str, Any] = dict(design_options or {})
    if excitation is None:
        design = design_excitation(robot, progress=progress, **options)
        excitation = design.trajectory
        seconds["design"] = design.seconds
    if validation_move is None:
        held_out: dict[str, Any] = dict(options, seed=int(options.get("seed", 0)) + 1, max_evaluations=20)
        validation_move = design_excitation(robot, **held_out).trajectory
    started = time.perf_counter()
    log = record_move(robot, plant, excitation, control_period=control_period, torque=torque)
    validation_log = record_move(robot, plant, validation_move, control_period=control_period, torque=torque)
    seconds["record"] = time.perf_counter() - started
    result = estimate_model(robot, log, validation_log=validation_log, **estimate_options)
    return result._replace(excitation=design, seconds={**seconds, **result.seconds})
