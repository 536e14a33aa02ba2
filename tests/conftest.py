"""Shared fixtures: robots are loaded once per session (loading parses URDFs and meshes)."""

from __future__ import annotations

import numpy as np
import pytest

import scara_pin


@pytest.fixture(scope="session")
def scara():
    return scara_pin.load_robot("scara")


@pytest.fixture(scope="session")
def scara4():
    return scara_pin.load_robot("scara-4dof")


@pytest.fixture(scope="session")
def load():
    """Cached loader: ``load("ur5")``."""
    cache: dict[str, scara_pin.Robot] = {}

    def _load(name: str) -> scara_pin.Robot:
        if name not in cache:
            cache[name] = scara_pin.load_robot(name)
        return cache[name]

    return _load


@pytest.fixture
def rng():
    return np.random.default_rng(20020701)


def random_state(robot, rng, speed=1.0):
    """A configuration inside the limits (finite part) and a random velocity."""
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    coords = rng.uniform(lower, upper)
    return robot.configuration(coords), speed * rng.uniform(-1, 1, robot.nv)
