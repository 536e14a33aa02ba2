"""The position guard and the braking safe state against a law that drives a joint into its limit.

A velocity servo on computed torque drives ONE joint towards its URDF limit at 0.98 of its
velocity limit (the other joints held), through :class:`~scara_pin.loop.ControlLoop` on a
:class:`~scara_pin.loop.SimulatedDriver` with the finite, stale, position and velocity guards and
the default safe state. What is checked is the plant's TRUE position (``driver.true_result``),
not the estimate: it never passes the limit, and the travel after the trip is the guard's
prediction (:meth:`~scara_pin.safety.Braking.stopping_distance` at the trip state).

The default run tries a representative subset (each arm's gravity-loaded second joint and its
lightest last joint, ideal and realistic plants); ``-m slow`` drives every limited joint of the
five arms into both limits on both plants (112 runs, 25 s on this machine). ``python
tests/test_braking.py`` prints the table of margins and travel ratios for the on-the-robot guide.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import scara_pin
from scara_pin.controllers import Controller
from scara_pin.loop import ControlLoop, SimulatedDriver
from scara_pin.plant import plant_preset
from scara_pin.safety import Braking, FiniteGuard, PositionGuard, StaleStateGuard, VelocityGuard
from scara_pin.trajectories import LSPB

ARMS = ("scara", "ur5", "panda", "tests/urdf/kuka_iiwa.urdf", "tests/urdf/ur5e_drake.urdf")
PRESETS = ("ideal", "realistic")
RAMP = 0.25  # [s] the servo's speed ramp
CRUISE = 0.12  # [s] at full speed before the joint is within braking distance
SPEED_FRACTION = 0.98
PERIOD = 1e-3
REALISTIC_FLOOR = 0.75
"""The lowest travel ratio on the realistic plant: unmodelled friction stops a joint early where
it is large against the braking torque (light wrists; the Panda's joint 3, whose braking joint 5's
12 N m limits through the coupling). Measured 0.80 at worst; never more than the prediction."""

_robots: dict[str, scara_pin.Robot] = {}


def _robot(name: str) -> scara_pin.Robot:
    if name not in _robots:
        _robots[name] = scara_pin.load_robot(name)
    return _robots[name]


class DriveToLimit(Controller):
    """Drives ``joint`` at ``velocity`` (a smooth ramp, then constant) and holds the others.

    A velocity servo on computed torque (PI in acceleration units, and an integral in torque
    units too, which a light joint's friction needs), the other joints on a stiff PD.
    """

    name = "drive-to-limit"

    def __init__(self, robot, joint: int, velocity: float, hold, *, kv=80.0, kp=6400.0, kd=160.0) -> None:
        super().__init__(robot)
        self.joint, self.velocity, self.hold = joint, velocity, np.array(hold, dtype=float)
        self.kv, self.kp, self.kd = kv, kp, kd
        self.integral = 0.0

    def reset(self, batch=None):
        super().reset(batch)
        self.integral = 0.0

    def _control(self, t, q, v, ref):
        command = -self.kp * (self.robot.coordinates(q) - self.hold) - self.kd * v
        ramp = min(t / RAMP, 1.0)
        desired = self.velocity * (1.0 - math.cos(math.pi * ramp)) / 2.0
        feedforward = self.velocity * math.pi / (2.0 * RAMP) * math.sin(math.pi * ramp)
        error = desired - v[self.joint]
        self.integral += error * PERIOD
        command[self.joint] = feedforward + self.kv * error + self.kv**2 / 4.0 * self.integral
        tau = self._dynamics.rnea(q, v, command)
        tau[self.joint] += self._limit[self.joint] * self.integral
        return tau


def adversarial_stop(name: str, joint: int, side: int, preset: str) -> dict:
    """Drive ``joint`` of arm ``name`` into its upper (side +1) or lower (-1) limit; what happened."""
    robot = _robot(name)
    lower, upper = robot.position_lower, robot.position_upper
    span = np.where(np.isfinite(upper - lower), upper - lower, 0.0)
    hold = np.clip(robot.neutral_coordinates(), lower + 0.05 * span, upper - 0.05 * span)
    speed = SPEED_FRACTION * robot.velocity_limit[joint]
    velocity = np.zeros(robot.nv)
    velocity[joint] = speed
    stop = Braking(robot, control_period=PERIOD, latency=0.0).stopping_distance(robot.configuration(hold), velocity)
    run_up = speed * (RAMP / 2 + CRUISE) + 1.1 * stop[joint] + 3e-3 * speed
    limit = upper[joint] if side > 0 else lower[joint]
    start = hold.copy()
    start[joint] = limit - side * min(run_up, 0.95 * (upper[joint] - lower[joint]))
    plant = robot if preset == "ideal" else plant_preset(preset, robot).build(robot)
    driver = SimulatedDriver(plant, control_period=PERIOD, initial_position=start)
    braking = Braking(robot, control_period=PERIOD, latency=driver.latency)
    guards = [FiniteGuard(robot.joint_names), StaleStateGuard(3), PositionGuard(braking), VelocityGuard(robot)]
    law = DriveToLimit(robot, joint, side * speed, start)
    duration = abs(start[joint] - limit) / speed + RAMP / 2 + 2 * stop[joint] / speed + 0.1
    loop = ControlLoop(law, LSPB(start, start, 1.0, 1.0), driver, guards=guards, control_period=PERIOD, check=False)
    run = loop.run(duration)
    true = driver.true_result(run.result).position[:, joint]
    out = {"trips": run.trips, "margin": float(np.min(side * (limit - true))), "loop": loop}
    if run.trips:
        k = int(np.searchsorted(run.result.t, run.trips[0].t))
        predicted = braking.stopping_distance(run.result.q[k], run.result.v[k])[joint]
        out.update(
            predicted=float(predicted),
            travel=float(np.max(side * (true[k:] - true[k]))),
            speed=float(abs(run.result.v[k, joint])),
            settled=float(np.ptp(true[-20:])),
        )
    return out


def _cases(subset: bool):
    for name in ARMS:
        robot = _robot(name)
        watched = np.flatnonzero(np.isfinite(robot.position_lower) & np.isfinite(robot.position_upper))
        for preset in PRESETS:
            for joint in watched:
                for side in (-1, 1):
                    if subset and not (joint in (1, watched[-1]) and (side > 0) == (preset == "realistic")):
                        continue
                    yield name, int(joint), side, preset


def _check(name, joint, side, preset):
    out = adversarial_stop(name, joint, side, preset)
    assert out["trips"], "the servo never tripped a guard"
    assert out["trips"][0].guard in ("position", "velocity"), out["trips"]
    assert out["margin"] >= 0.0, f"the true position passed the limit by {-out['margin']:.3g}"
    ratio = out["travel"] / out["predicted"]
    assert ratio <= 1.1, f"travelled {out['travel']:.4g} after the trip, predicted {out['predicted']:.4g}"
    assert ratio >= (0.9 if preset == "ideal" else REALISTIC_FLOOR), ratio
    assert out["settled"] < 1e-4  # at rest and held at the end
    assert out["speed"] > 0.9 * _robot(name).velocity_limit[joint]  # it was driven at speed


@pytest.mark.parametrize(("name", "joint", "side", "preset"), list(_cases(subset=True)))
def test_the_true_position_stops_inside_the_limit_where_the_guard_predicted(name, joint, side, preset):
    _check(name, joint, side, preset)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "joint", "side", "preset"), list(_cases(subset=False)))
def test_every_limited_joint_stops_inside_both_limits_on_both_plants(request, name, joint, side, preset):
    if "slow" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("the full sweep runs with -m slow (the default run tries a representative subset)")
    _check(name, joint, side, preset)


def main() -> None:
    """Print each arm's worst margin and travel ratios (the on-the-robot guide's table)."""
    rows: dict[tuple[str, str], list] = {}
    for case in _cases(subset=False):
        out = adversarial_stop(*case)
        if not out["trips"]:
            print("no trip:", case)
            continue
        rows.setdefault((case[0], case[3]), []).append((out["margin"], out["travel"] / out["predicted"]))
    print("| arm | plant | runs | least margin to the limit [mrad] | travel / prediction |")
    print("|---|---|---|---|---|")
    for (name, preset), values in rows.items():
        margins, ratios = np.array(values).T
        print(
            f"| {name.split('/')[-1].removesuffix('.urdf')} | {preset} | {len(values)} | {margins.min() * 1e3:.3f} "
            f"| {ratios.min():.3f} - {ratios.max():.3f} |"
        )


if __name__ == "__main__":
    sys.exit(main())
