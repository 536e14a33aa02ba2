"""The controller interface: one call, ``compute(t, q, v, ref) -> tau``, plus ``reset()``.

Every controller declares its gains once, as :class:`Gain` entries in its class attribute
``gains``; the registry (:data:`scara_pin.controllers.CONTROLLERS`), the CLI's options, the
scenario reader and :meth:`Controller.parameters` all read that declaration.

Embedding (a real 1 kHz loop): :meth:`Controller.compute` returns a fresh array the caller
owns; gains are read-only after construction (build a new controller to change them);
:meth:`Controller.reset` forgets everything a run leaves behind. Each controller owns its
Pinocchio ``Data``, so two controllers on one robot may run in two threads. One controller
object is not thread-safe: its integrators and last-call state belong to one loop.

Batches: after ``reset(batch=B)`` a controller takes the states of B arms at once, ``q`` of shape
``(B, nq)`` and ``v`` of ``(B, nv)``, under one reference, and returns ``(B, nv)`` torques. The
laws are written once, in elementwise numpy that serves ``(nv,)`` and ``(B, nv)`` alike; model
calls go through :class:`~scara_pin.dynamics.Dynamics` (one forest call or a loop over members),
so each member's torque is exactly the one the controller computes for that arm alone.
"""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar, NamedTuple

import numpy as np

from ..dynamics import Dynamics
from ..errors import InvalidArgument, InvalidGain, InvalidReference, InvalidState
from ..robot import Requirement, Robot, is_real_number
from ..trajectories import Reference

__all__ = ["Controller", "Gain", "matrix_times", "per_joint_gain"]


class Gain(NamedTuple):
    """One parameter of a controller, declared once.

    Attributes:
        name: keyword of the constructor and key in scenario files and ``parameters()``.
        option: the CLI option that sets it (without ``--``).
        help: one line for the CLI, with units.
        allow_zero: whether 0 is allowed (else > 0).
        flag: a boolean option instead of per-joint numbers.
    """

    name: str
    option: str
    help: str
    allow_zero: bool = False
    flag: bool = False


class _ReadOnlyGain:
    """A declared gain: set once (in the constructor), read-only afterwards."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, controller, owner=None):
        if controller is None:
            return self
        try:
            return controller.__dict__[self.name]
        except KeyError:
            raise AttributeError(f"gain {self.name} is not set yet") from None

    def __set__(self, controller, value) -> None:
        if self.name in controller.__dict__:
            raise AttributeError(
                f"gain {self.name} of {type(controller).__name__} is read-only after construction; "
                "build a new controller"
            )
        controller.__dict__[self.name] = value


def matrix_times(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``matrix @ vector`` for one arm, or member by member for a batch ((B, n, n) and (B, n)).

    Member by member on purpose: a stacked ``matmul`` may take another BLAS kernel than the
    single product, and a member must come out exactly as it does alone.
    """
    if matrix.ndim == 2:
        return matrix @ vector
    return np.array([m @ x for m, x in zip(matrix, vector, strict=True)])


def per_joint_gain(name: str, value, nv: int, *, allow_zero: bool = False) -> np.ndarray:
    """``value`` (a real number or nv of them) as a read-only per-joint array, > 0 (or >= 0).

    Raises:
        InvalidGain: not numbers (strings and booleans included), wrong length, not finite, or
            the wrong sign; the message names the gain.
    """
    if isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise InvalidGain(f"gain {name} must be a number or one number per joint, got {value!r}")
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidGain(f"gain {name} must be a number or one number per joint, got {value!r}") from None
    if array.ndim == 1 and not all(is_real_number(x) for x in np.asarray(value, dtype=object).ravel()):
        raise InvalidGain(f"gain {name} must hold numbers only, got {value!r}")
    if array.ndim == 0:
        array = np.full(nv, float(array))
    if array.shape != (nv,):
        raise InvalidGain(f"gain {name} must be a scalar or have {nv} entries (one per joint), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidGain(f"gain {name} must be finite, got {array.tolist()}")
    if allow_zero and not np.all(array >= 0):
        raise InvalidGain(f"gain {name} must be >= 0 for every joint, got {array.tolist()}")
    if not allow_zero and not np.all(array > 0):
        raise InvalidGain(f"gain {name} must be > 0 for every joint, got {array.tolist()}")
    array.flags.writeable = False
    return array


class Controller(abc.ABC):
    """A joint-torque controller for one robot.

    Subclasses implement :meth:`_control`; :meth:`compute` checks the inputs and limits the
    result to the URDF effort limits; :attr:`saturated` tells which joints sat at a limit.
    Everything a controller needs besides the state comes in at construction.

    Args:
        robot: the model the controller uses (may differ from the simulated plant). Only its
            effort limits are required (a torque law clamps to them). A law with a model term
            (``ct``, ``vs-eq``) also feeds forward the model's joint friction
            (:attr:`~scara_pin.Robot.friction`, :meth:`~scara_pin.robot.Friction.feedforward`); the
            nominal URDF model believes in none, an identified one
            (:func:`scara_pin.identification.apply_model`) in what was identified.
    """

    name: ClassVar[str] = "controller"
    gains: ClassVar[tuple[Gain, ...]] = ()
    """The controller's parameters, declared once (see :class:`Gain`)."""

    def __init__(self, robot: Robot) -> None:
        robot.check_complete((Requirement.EFFORT,))
        self.robot = robot
        self.data = robot.model.createData()
        self._limit = np.array(robot.effort_limit, dtype=float)
        self._negative_limit = -self._limit
        nv = robot.nv
        self._reference_shapes = ((nv,), (nv,), (nv,))
        # Without continuous joints the position error is a plain difference (the fast path).
        self._plain_error = not robot.has_continuous
        self._single = Dynamics(robot.model, self.data)
        friction = robot.friction
        self._friction = friction if friction.active else None  # None: the frictionless fast path
        self._batches: dict[int, Dynamics] = {}
        Controller.reset(self)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for gain in cls.gains:  # a descriptor per gain: the other attributes keep plain assignment
            if not isinstance(getattr(cls, gain.name, None), _ReadOnlyGain):
                setattr(cls, gain.name, _ReadOnlyGain(gain.name))

    def _gain(self, name: str, value) -> np.ndarray:
        """Validate the declared gain ``name`` as a per-joint array."""
        spec = next(gain for gain in type(self).gains if gain.name == name)
        label = name if spec.option == name else f"{name} ({spec.option})"
        return per_joint_gain(label, value, self.robot.nv, allow_zero=spec.allow_zero)

    @staticmethod
    def _period(value) -> float:
        """A control period [s] for a law that predicts over its tick, or InvalidArgument."""
        if not (is_real_number(value) and 0 < value < math.inf):
            raise InvalidArgument(f"control_period must be a finite number > 0 [s], got {value!r}")
        return float(value)

    @staticmethod
    def _flag(name: str, value) -> bool:
        """A declared boolean option, or InvalidGain naming it."""
        if not isinstance(value, (bool, np.bool_)):
            raise InvalidGain(f"{name} must be true or false, got {value!r}")
        return bool(value)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: Reference) -> np.ndarray:
        """Joint torques for the current state, limited to the effort limits.

        Args:
            t: time [s].
            q: measured configuration (size nq; (cos, sin) pairs for continuous joints).
            v: measured joint velocity (size nv) [rad/s or m/s].
            ref: desired motion at ``t`` in joint coordinates (size nv each).

        Returns:
            A new array of torques [N m or N], size nv, with ``|tau| <= effort_limit``; the caller
            owns it (changing it changes nothing in the controller).

        Raises:
            InvalidState: the state has the wrong size, or the torque came out non-finite
                (a NaN or inf in the state or reference).
            InvalidReference: ``ref`` is not a :class:`Reference` of arrays of size nv.
        """
        if not (isinstance(q, np.ndarray) and isinstance(v, np.ndarray)):
            q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        if (q.shape, v.shape) != self._state_shapes:
            sized = "one arm" if self.batch is None else f"a batch of {self.batch} (reset() for one arm)"
            raise InvalidState(
                f"state must have q of shape {self._state_shapes[0]} and v of shape {self._state_shapes[1]}, "
                f"got {q.shape} and {v.shape}; the controller is reset for {sized}"
            )
        try:
            shapes = (ref.q.shape, ref.v.shape, ref.a.shape)
        except AttributeError:
            ref = self._as_reference(ref)
            shapes = (ref.q.shape, ref.v.shape, ref.a.shape)
        if shapes != self._reference_shapes:
            raise InvalidReference(
                f"reference must have q, v, a of size {self.robot.nv} (one per joint), got shapes "
                f"{shapes[0]}, {shapes[1]}, {shapes[2]}"
            )
        tau = self._control(t, q, v, ref)
        # The sum of squares is the fast test; it overflows past 1e154, so a large finite torque is
        # looked at element by element before it is called non-finite.
        if not math.isfinite(np.vdot(tau, tau)) and not np.isfinite(tau).all():
            raise InvalidState(f"non-finite torque at t={t}: check q, v and the reference for NaN or inf")
        np.maximum(tau, self._negative_limit, out=tau)
        np.minimum(tau, self._limit, out=tau)
        self._last_tau = tau.copy()
        return tau

    @staticmethod
    def _as_reference(ref) -> Reference:
        if ref is None:
            raise InvalidReference("ref is None; pass the desired motion as Reference(q, v, a) (trajectory.sample(t))")
        try:
            q, v, a = ref
            return Reference(np.asarray(q, dtype=float), np.asarray(v, dtype=float), np.asarray(a, dtype=float))
        except (TypeError, ValueError):
            raise InvalidReference(f"ref must be a Reference(q, v, a) of numbers, got {type(ref).__name__}") from None

    @abc.abstractmethod
    def _control(self, t: float, q: np.ndarray, v: np.ndarray, ref: Reference) -> np.ndarray:
        """Unlimited torque command; a fresh array :meth:`compute` may change in place."""

    def reset(self, batch: int | None = None) -> None:
        """Forget what the last run left behind (last torque and saturation; subclasses: more).

        Args:
            batch: take the states of this many arms at once from now on (None: one arm).

        Raises:
            InvalidArgument: ``batch`` is not a whole number >= 1 (or None).
        """
        if batch is not None and (isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1):
            raise InvalidArgument(f"batch must be a whole number >= 1 or None, got {batch!r}")
        robot = self.robot
        self.batch = None if batch is None else int(batch)
        self._state_shapes: tuple[tuple[int, ...], tuple[int, ...]]
        if self.batch is None:
            self._dynamics = self._single
            self._state_shapes = ((robot.nq,), (robot.nv,))
        else:
            if self.batch not in self._batches:
                self._batches[self.batch] = Dynamics([robot.model] * self.batch)
            self._dynamics = self._batches[self.batch]
            self._state_shapes = ((self.batch, robot.nq), (self.batch, robot.nv))
        self._last_tau = self._zeros()

    def _add_friction_feedforward(self, tau: np.ndarray, ref: Reference) -> np.ndarray:
        """``tau`` plus the model's friction at the desired velocity (in place; unchanged without friction)."""
        if self._friction is not None:
            tau += self._friction.feedforward(ref.v)
        return tau

    def _zeros(self) -> np.ndarray:
        """Zeros of one torque (nv) or of the batch's (batch, nv)."""
        return np.zeros(self._state_shapes[1])

    def _predict_through_delay(self, q, v, pending: list[np.ndarray], period: float):
        """The state when this tick's torque starts to act: the model driven by the torques in flight.

        For a law that knows its loop's computation delay (``delay_ticks``): ``pending`` are the
        torques computed (and clamped) in the last ticks that have not acted yet, oldest first.
        """
        dynamics = self._dynamics
        for torque in pending:
            acceleration = dynamics.aba(q, v, torque)
            v = v + period * acceleration
            q = q + v * period if self._plain_error else dynamics.integrate(q, v * period)
        return q, v

    @property
    def saturated(self) -> np.ndarray:
        """Which joints were at their effort limit at the last :meth:`compute`."""
        return np.abs(self._last_tau) >= self._limit

    @property
    def sigma(self) -> np.ndarray | None:
        """The sliding variable of the last call, for sliding-mode controllers; else ``None``."""
        return None

    def sigma_record(self) -> Any:
        """What a loop keeps of this tick's sigma, cheaply (:meth:`sigma_history` turns records into sigma).

        The default is :attr:`sigma` itself; a law may return a cheaper record it never changes
        afterwards.
        """
        return self.sigma

    def sigma_history(self, records: list) -> np.ndarray:
        """The sigma of each tick from the records :meth:`sigma_record` gave, as one (ticks, ...) array."""
        return np.array(records)

    @classmethod
    def gain_names(cls) -> tuple[str, ...]:
        """Names of the declared gains, in declaration order."""
        return tuple(gain.name for gain in cls.gains)

    def parameters(self) -> dict[str, Any]:
        """The name and every declared gain as the law uses it, as plain lists (for saving)."""
        out: dict[str, Any] = {"name": self.name}
        for gain in type(self).gains:
            value = getattr(self, gain.name)
            out[gain.name] = bool(value) if gain.flag else np.asarray(value).tolist()
        return out
