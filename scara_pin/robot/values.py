"""Numbers and arrays the robot modules check and share: real numbers, angle wrapping, read-only arrays."""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import InvalidState

__all__ = ["is_real_number", "wrap_angle"]


def is_real_number(value) -> bool:
    """True for a real number (Python or numpy int/float), False for bools, strings, arrays."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def wrap_angle(angle):
    """``angle`` [rad] mapped to [-pi, pi): the short way round."""
    return np.remainder(angle + math.pi, 2 * math.pi) - math.pi


def checked_vector(name: str, value, size: int, *, batch: bool = False) -> np.ndarray:
    """``value`` as a finite float vector of ``size`` (rows of them with ``batch``), or InvalidState naming ``name``."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,) and not (batch and array.ndim == 2 and array.shape[1] == size):
        allowed = f"({size},) or (batch, {size})" if batch else f"({size},)"
        raise InvalidState(f"{name} must have shape {allowed}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidState(f"{name} must be finite, got {array}")
    return array


def read_only(array) -> np.ndarray:
    """A read-only float copy of ``array``."""
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out


def read_only_int(values) -> np.ndarray:
    """A read-only int copy of ``values``."""
    out = np.array(values, dtype=int)
    out.flags.writeable = False
    return out
