"""Model calls for one arm or for a batch of arms in lockstep: ``(nv,)`` or ``(batch, nv)`` arrays.

A batch's members share one kinematic structure (same joints, same kinematic placements) and may
differ in everything else: masses, inertias, payload, armature. The vector-valued calls (ABA,
RNEA, gravity, nonlinear effects, configuration integration) go through a *forest*: one Pinocchio
model holding every member as its own tree hung from the universe. Pinocchio's recursions treat
each tree on its own, so one call on the forest computes every member with exactly the operations
of that member's own model, in C++, instead of one Python call per member (on the 2-DOF SCARA:
0.47 us per member and call against 1.1 us for a loop). The forest is checked against the
members' own models when it is built, bit for bit; where it does not agree (or cannot be built:
mimic joints) the calls loop over the members instead. Matrix-valued calls (CRBA, the inverse
inertia) always loop over the members: a forest's inertia matrix is mostly zeros.

A single arm (``batch`` None) takes the same calls on ``(nq,)`` and ``(nv,)`` arrays, bound
straight to Pinocchio's functions.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from .errors import InvalidArgument

__all__ = ["Dynamics"]


class Dynamics:
    """Pinocchio's dynamics for one model or for a batch of structurally equal models.

    Args:
        models: one model per member, or a single model (``batch`` is then None and the calls
            take 1-D arrays).
        data: for a single model, its ``Data`` to use (default: a new one).

    Attributes:
        batch: the member count, or None for a single model.
        aba(q, v, tau): the joint acceleration.
        rnea(q, v, a): the torque producing ``a``.
        gravity(q): the generalised gravity ``G(q)``.
        nonlinear_effects(q, v): ``C(q, v) v + G(q)``.
        integrate(q, displacement): the configuration moved by ``displacement`` (Pinocchio's
            ``integrate``: continuous joints stay on their circle).
    """

    def __init__(self, models: pin.Model | Sequence[pin.Model], data: pin.Data | None = None) -> None:
        self.aba: Callable[..., np.ndarray]
        self.rnea: Callable[..., np.ndarray]
        self.gravity: Callable[..., np.ndarray]
        self.nonlinear_effects: Callable[..., np.ndarray]
        self.integrate: Callable[..., np.ndarray]
        first = models if isinstance(models, pin.Model) else next(iter(models), None)
        if first is None:
            raise InvalidArgument("a batch needs at least one model")
        self.nq, self.nv = first.nq, first.nv
        if isinstance(models, pin.Model):
            self.batch: int | None = None
            self.models = [models]
            self.datas = [models.createData() if data is None else data]
            model, data = self.models[0], self.datas[0]
            self.aba = functools.partial(pin.aba, model, data)
            self.rnea = functools.partial(pin.rnea, model, data)
            self.gravity = functools.partial(pin.computeGeneralizedGravity, model, data)
            self.nonlinear_effects = functools.partial(pin.nonLinearEffects, model, data)
            self.integrate = functools.partial(pin.integrate, model)
            self.forest = False
        else:
            self.models = list(models)
            _check_same_structure(self.models)
            self.batch = len(self.models)
            self.datas = [model.createData() for model in self.models]
            forest = _forest(self.models)
            self.forest = forest is not None and self._forest_agrees(forest)
            source = self._on_forest if self.forest else self._per_member
            self.aba = functools.partial(source, pin.aba)
            self.rnea = functools.partial(source, pin.rnea)
            self.gravity = functools.partial(source, pin.computeGeneralizedGravity)
            self.nonlinear_effects = functools.partial(source, pin.nonLinearEffects)
            self.integrate = self._integrate_on_forest if self.forest else self._integrate_per_member

    def _on_forest(self, function, *arrays: np.ndarray) -> np.ndarray:
        """One call on the forest: the members' rows laid end to end, the result split back."""
        flat = [np.ravel(array) for array in arrays]
        return function(self._forest, self._forest_data, *flat).reshape(self.batch, self.nv)

    def _per_member(self, function, *arrays: np.ndarray) -> np.ndarray:
        """One call per member, with the member's own model."""
        return np.array(list(map(function, self.models, self.datas, *arrays)))

    def _integrate_on_forest(self, q: np.ndarray, displacement: np.ndarray) -> np.ndarray:
        return pin.integrate(self._forest, np.ravel(q), np.ravel(displacement)).reshape(self.batch, self.nq)

    def _integrate_per_member(self, q: np.ndarray, displacement: np.ndarray) -> np.ndarray:
        return np.array(list(map(pin.integrate, self.models, q, displacement)))

    def _forest_agrees(self, forest: pin.Model) -> bool:
        """Whether ``forest`` reproduces every member's own model to the bit, at a random state."""
        self._forest, self._forest_data = forest, forest.createData()
        rng = np.random.default_rng(0)
        model = self.models[0]
        q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)) for _ in self.models])
        v = rng.normal(size=(len(self.models), model.nv))
        a = rng.normal(size=v.shape)
        for function, arrays in (
            (pin.aba, (q, v, a)),
            (pin.rnea, (q, v, a)),
            (pin.computeGeneralizedGravity, (q,)),
            (pin.nonLinearEffects, (q, v)),
        ):
            if not np.array_equal(self._on_forest(function, *arrays), self._per_member(function, *arrays)):
                return False
        return np.array_equal(self._integrate_on_forest(q, v), self._integrate_per_member(q, v))

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``H(q)``, symmetric: (nv, nv), or (batch, nv, nv) by CRBA per member."""
        if self.batch is None:
            return _symmetric(pin.crba(self.models[0], self.datas[0], q))
        return _symmetric(np.array(list(map(pin.crba, self.models, self.datas, q))))

    def inverse_inertia(self, q: np.ndarray) -> np.ndarray:
        """``H(q)^-1``, symmetric: (nv, nv), or (batch, nv, nv) per member."""
        if self.batch is None:
            return _symmetric(pin.computeMinverse(self.models[0], self.datas[0], q))
        return _symmetric(np.array(list(map(pin.computeMinverse, self.models, self.datas, q))))


def _symmetric(matrix: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose upper triangle Pinocchio filled (versions differ on the lower); stacks too.

    One selection through a kept mask: ``numpy.triu`` twice cost 8.7 us on a 2 x 2.
    """
    return np.where(_upper_mask(matrix.shape[-1]), matrix, matrix.swapaxes(-1, -2))


@functools.cache
def _upper_mask(n: int) -> np.ndarray:
    mask = np.triu(np.ones((n, n), dtype=bool))
    mask.flags.writeable = False
    return mask


def _check_same_structure(models: Sequence[pin.Model]) -> None:
    first = models[0]
    for index, model in enumerate(models[1:], start=1):
        same = (
            (model.nq, model.nv, model.njoints) == (first.nq, first.nv, first.njoints)
            and list(model.parents) == list(first.parents)
            and [j.shortname() for j in model.joints] == [j.shortname() for j in first.joints]
        )
        if not same:
            raise InvalidArgument(
                f"batch member {index} ({model.name}) has another kinematic structure than member 0 "
                f"({first.name}): a batch runs one arm with different masses, not different arms"
            )


def _forest(models: Sequence[pin.Model]) -> pin.Model | None:
    """One model holding every member as its own tree under the universe; None where it cannot."""
    if any("Mimic" in joint.shortname() for joint in models[0].joints):
        return None
    forest = pin.Model()
    forest.gravity = models[0].gravity
    armature = []
    for index, model in enumerate(models):
        offset = forest.njoints - 1
        for joint in range(1, model.njoints):
            parent = model.parents[joint]
            added = forest.addJoint(
                0 if parent == 0 else parent + offset,
                model.joints[joint],
                model.jointPlacements[joint],
                f"member{index}/{model.names[joint]}",
            )
            forest.inertias[added] = model.inertias[joint]
        armature.append(np.asarray(model.armature))
    forest.armature = np.concatenate(armature)
    return forest
