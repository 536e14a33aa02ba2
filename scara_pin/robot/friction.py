"""The friction a controller's model believes in: per joint viscous, Coulomb and a constant offset.

``f(v) = viscous v + coulomb sgn(v) + offset`` per joint, the form identification estimates
(:mod:`scara_pin.identification`) and a model-based law feeds forward
(:meth:`Friction.feedforward`). It is the model's belief, not the plant's friction: the plant's
(with its breakaway level and Stribeck dip) is :class:`scara_pin.plant.JointFriction`.

A :class:`~scara_pin.robot.Robot` carries one (:attr:`~scara_pin.robot.Robot.friction`), none
(zeros) unless given by :meth:`~scara_pin.robot.Robot.with_friction` or an identified model
(:func:`scara_pin.identification.apply_model`); ``with_friction("urdf")`` seeds it from the URDF's
``<dynamics damping friction>``. None by default on purpose: several URDFs carry placeholder
``<dynamics>`` values (xArm7: 10 N m s/rad on its base joints) that the project's ideal plant does
not have, and a law that fed them forward would track that plant worse than it does today.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["FEEDFORWARD_VELOCITY", "Friction"]

FEEDFORWARD_VELOCITY = 0.01
"""Width of the Coulomb term's ramp in :meth:`Friction.feedforward` [rad/s or m/s].

Well below the speeds a move spends its time at (and below the realistic plant's Stribeck
velocity, 0.05 rad/s), so the feed-forward is the full ``coulomb sgn(v_d)`` everywhere but within
0.01 rad/s of a reversal, where a step of ``2 coulomb`` would otherwise hit the actuator.
"""


class Friction(NamedTuple):
    """Per-joint friction of the form ``viscous v + coulomb sgn(v) + offset``.

    Attributes:
        viscous: [N m s/rad or N s/m], >= 0.
        coulomb: [N m or N], >= 0.
        offset: a constant torque (a drive's current offset, gravity the model lacks, asymmetric
            friction) [N m or N].
    """

    viscous: np.ndarray
    coulomb: np.ndarray
    offset: np.ndarray

    @classmethod
    def zero(cls, nv: int) -> Friction:
        """No friction on ``nv`` joints."""
        return cls(np.zeros(nv), np.zeros(nv), np.zeros(nv))

    @classmethod
    def of_urdf(cls, robot) -> Friction:
        """The URDF's ``<dynamics damping friction>`` (viscous, Coulomb) of ``robot``, no offset."""
        return cls(robot.joint_damping, robot.joint_friction, np.zeros(robot.nv))

    @property
    def active(self) -> bool:
        """Whether any term is non-zero."""
        return bool(np.any(self.viscous) or np.any(self.coulomb) or np.any(self.offset))

    def torque(self, velocity: np.ndarray) -> np.ndarray:
        """``f(v)`` at ``velocity`` (``(nv,)`` or ``(N, nv)``), with ``sgn(0) = 0`` [N m or N]."""
        return self.viscous * velocity + self.coulomb * np.sign(velocity) + self.offset

    def feedforward(self, desired_velocity: np.ndarray) -> np.ndarray:
        """What a law feeds forward: ``f`` at the desired velocity, its sign ramped over :data:`FEEDFORWARD_VELOCITY`.

        At the desired velocity, not the measured one: the reference is smooth and noise-free, so
        the term cannot chatter with the encoder's noise or flip with the tracking error near rest;
        the ramp makes it continuous through a reversal (``sgn`` would step by ``2 coulomb`` there).
        The offset is fed forward always (at rest too).
        """
        ramp = np.clip(desired_velocity * (1.0 / FEEDFORWARD_VELOCITY), -1.0, 1.0)
        return self.viscous * desired_velocity + self.coulomb * ramp + self.offset
