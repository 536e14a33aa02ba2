"""The position guard and the braking safe state against a law that drives a joint into its limit.

A velocity servo on computed torque drives ONE joint towards its URDF limit at 0.98 of its
velocity limit (the other joints held), through :class:`~scara_pin.loop.ControlLoop` on a
:class:`~scara_pin.loop.SimulatedDriver` with the finite, stale, position and velocity guards and
the default safe state. What is checked is the plant's TRUE position (``driver.true_result``),
not the estimate: it never passes the limit, and the travel after the trip is the guard's
prediction (:meth:`~scara_pin.safety.Braking.stopping_distance` at the trip state).

On the realistic plant the controller's model either has no friction (the plant's brakes harder
than the plan: a joint may stop short, never further) or knows the plant's viscous and Coulomb
friction (the stop is the prediction within 10 %, but for the one-tick stop of the UR5e's wrist 3).
The default run tries a representative subset (each arm's gravity-loaded second joint and its
lightest last joint, and the joints the unknown friction stops earliest); ``-m slow`` drives every
limited joint of the five arms into both limits on the ideal plant and on the realistic one with
the friction unknown and known (168 runs, 37 s on this machine). ``python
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
from scara_pin.robot import Friction
from scara_pin.safety import Braking, FiniteGuard, PositionGuard, StaleStateGuard, VelocityGuard
from scara_pin.trajectories import LSPB

ARMS = ("scara", "ur5", "panda", "tests/urdf/kuka_iiwa.urdf", "tests/urdf/ur5e_drake.urdf")
RAMP = 0.25  # [s] the servo's speed ramp
CRUISE = 0.12  # [s] at full speed before the joint is within braking distance
SPEED_FRACTION = 0.98
PERIOD = 1e-3
REALISTIC_SUBSTEPS = 1
"""Plant steps per period on the realistic plant: one, as everywhere. A light wrist's viscous time
constant is about one tick (the iiwa's joint 5: ``m / b = 1.1 ms``, ``m = 1 / (H^-1)_ii``); the
plant integrates its friction inside the RK4 stages (second order, exact for a held torque on one
joint), and ten steps a period move no ratio of the table by more than 0.011 (UR5e wrist 3 with
the friction known: 0.879 at one, 0.876 at ten). The implicit Euler viscous step this plant once
had needed ten (0.47 of the iiwa joint 5's speed taken off a tick against 0.59). Set it to 10 and run
``main()`` to repeat that comparison."""
UNKNOWN_FRICTION_FLOOR = 0.65
"""The lowest travel ratio on the realistic plant when the controller's model has no friction:
the plant's friction, which the braking does not count on, stops a joint early where it is large
against the braking torque (light wrists; the Panda's joint 3, whose braking joint 5's 12 N m
limits through the coupling; the iiwa's and the UR5e's last joints, whose friction at full speed
is 3-7 times their braking torque). Shorter is safe; this floor only catches a safe state that
stops dead. Measured 0.691 at worst (UR5e wrist 3); never more than 1.000 of the prediction."""

KNOWN_FRICTION_FLOOR = 0.85
"""The lowest travel ratio on the realistic plant with its friction known. Within 10 % everywhere
but the lightest last joints, whose stop lasts one tick inside the drive's 1 ms torque lag: the
lag spreads the step from the servo's friction-cancelling torque to the braking one over three
ticks, where the braking model takes it as a delay (UR5e wrist 3: 0.879, the iiwa's joint 7: 0.921)."""

_robots: dict[tuple[str, bool], scara_pin.Robot] = {}


def _robot(name: str, known_friction: bool = False) -> scara_pin.Robot:
    """Arm ``name``; with ``known_friction`` its model believes in the realistic plant's friction.

    That is the plant's viscous and Coulomb terms (``plant_preset("realistic", robot)``), which an
    identified model (``--model``) estimates; not its breakaway level nor its Stribeck dip, which
    the model's form does not have.
    """
    if (name, known_friction) not in _robots:
        robot = scara_pin.load_robot(name)
        if known_friction:
            table = plant_preset("realistic", robot).friction
            assert isinstance(table, dict)
            viscous = np.broadcast_to(np.asarray(table["viscous"], dtype=float), robot.nv)
            coulomb = np.broadcast_to(np.asarray(table["coulomb"], dtype=float), robot.nv)
            robot = robot.with_friction(Friction(viscous.copy(), coulomb.copy(), np.zeros(robot.nv)))
        _robots[name, known_friction] = robot
    return _robots[name, known_friction]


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


def adversarial_stop(name: str, joint: int, side: int, preset: str, known_friction: bool = False) -> dict:
    """Drive ``joint`` of arm ``name`` into its upper (side +1) or lower (-1) limit; what happened.

    ``known_friction``: the controller's model (the servo's, the guard's, the safe state's)
    believes in the realistic plant's friction (see :func:`_robot`); the plant is the same.
    """
    robot = _robot(name, known_friction)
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
    body = _robot(name)  # the plant is built from the URDF's model either way
    plant = body if preset == "ideal" else plant_preset(preset, body).build(body)
    substeps = 1 if preset == "ideal" else REALISTIC_SUBSTEPS
    driver = SimulatedDriver(plant, control_period=PERIOD, initial_position=start, plant_substeps=substeps)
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


SHORT_STOPPERS = {"panda": (2,), "tests/urdf/kuka_iiwa.urdf": (4,), "tests/urdf/ur5e_drake.urdf": (5,)}
"""Joints the realistic plant's unmodelled friction stops early (0.70-0.80 of the prediction):
the default run tries them with the friction unknown and known."""


def _cases(subset: bool):
    for name in ARMS:
        robot = _robot(name)
        watched = np.flatnonzero(np.isfinite(robot.position_lower) & np.isfinite(robot.position_upper))
        for preset, known in (("ideal", False), ("realistic", False), ("realistic", True)):
            for joint in watched:
                for side in (-1, 1):
                    if subset:
                        short = SHORT_STOPPERS.get(name, ())
                        if preset == "ideal":
                            picked = joint in (1, watched[-1]) and side < 0
                        else:
                            picked = joint in ((watched[-1], *short) if known else (1, *short)) and side > 0
                        if not picked:
                            continue
                    yield name, int(joint), side, preset, known


def _check(name, joint, side, preset, known):
    out = adversarial_stop(name, joint, side, preset, known)
    assert out["trips"], "the servo never tripped a guard"
    assert out["trips"][0].guard in ("position", "velocity"), out["trips"]
    assert out["margin"] >= 0.0, f"the true position passed the limit by {-out['margin']:.3g}"
    ratio = out["travel"] / out["predicted"]
    assert ratio <= 1.1, f"travelled {out['travel']:.4g} after the trip, predicted {out['predicted']:.4g}"
    # Within 10 % of the prediction wherever the model knows the plant's friction (none on the
    # ideal plant); shorter allowed where the plant rubs more than the model believes.
    floor = 0.9 if preset == "ideal" else KNOWN_FRICTION_FLOOR if known else UNKNOWN_FRICTION_FLOOR
    assert ratio >= floor, f"travelled {out['travel']:.4g} after the trip, predicted {out['predicted']:.4g}"
    assert out["settled"] < 1e-4  # at rest and held at the end
    assert out["speed"] > 0.9 * _robot(name).velocity_limit[joint]  # it was driven at speed


CASE_NAMES = ("name", "joint", "side", "preset", "known_friction")


@pytest.mark.parametrize(CASE_NAMES, list(_cases(subset=True)))
def test_the_true_position_stops_inside_the_limit_where_the_guard_predicted(name, joint, side, preset, known_friction):
    _check(name, joint, side, preset, known_friction)


@pytest.mark.slow
@pytest.mark.parametrize(CASE_NAMES, list(_cases(subset=False)))
def test_every_limited_joint_stops_inside_both_limits_on_both_plants(
    request, name, joint, side, preset, known_friction
):
    if "slow" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("the full sweep runs with -m slow (the default run tries a representative subset)")
    _check(name, joint, side, preset, known_friction)


def main() -> None:
    """Print each arm's worst margin and travel ratios (the on-the-robot guide's table)."""
    rows: dict[tuple[str, str], list] = {}
    for case in _cases(subset=False):
        out = adversarial_stop(*case)
        if not out["trips"]:
            print("no trip:", case)
            continue
        plant = case[3] + (", friction known" if case[4] else "")
        rows.setdefault((case[0], plant), []).append((out["margin"], out["travel"] / out["predicted"], case[1]))
    print("| arm | plant | runs | least margin to the limit [mrad] | travel / prediction | shortest stop |")
    print("|---|---|---|---|---|---|")
    for (name, plant), values in rows.items():
        margins, ratios, joints = (np.array(column) for column in zip(*values, strict=True))
        shortest = scara_pin.load_robot(name).joint_names[int(joints[np.argmin(ratios)])]
        print(
            f"| {name.split('/')[-1].removesuffix('.urdf')} | {plant} | {len(values)} | {margins.min() * 1e3:.3f} "
            f"| {ratios.min():.3f} - {ratios.max():.3f} | {shortest} |"
        )


if __name__ == "__main__":
    sys.exit(main())
