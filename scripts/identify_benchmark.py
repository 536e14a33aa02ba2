"""Identification on true plants that differ from the URDF: parameter errors, held-out prediction, timing.

Each arm's true plant: link masses and inertias off by 15-20 % (alternately heavier and lighter),
a tool payload, armature, and the realistic preset's friction (with its Stribeck breakaway, which
the identified form lacks), encoder, actuator lag and one tick of delay. The excitation is
designed on the nominal model, run through the ordinary control loop on the true plant, and the
model is estimated from the log; a held-out move validates it.

Printed per arm: the excitation's condition number before/after and its design time; the base
parameters' relative errors; friction errors; the held-out torque prediction error per joint
(nominal URDF vs identified; the target is <= 3 % on every joint); the consistent solve's time; and
the bias of using the commanded torque instead of the torque that acted.

``--friction no-stribeck`` keeps everything but the breakaway (``static = coulomb``: the plant's
friction is then of the identified form), to measure the floor of realistic sensing alone; it
prints every base parameter that misses 1 % with its absolute error against its standard deviation.
With the default ``--friction realistic`` the Stribeck bias is measured too: per joint the
identified Coulomb level against the plant's Coulomb and breakaway levels, and the held-out error
on the slow samples (``|v| < 0.1 rad/s``, which the estimate drops) against the rest.

Run ``python scripts/identify_benchmark.py`` (all arms) or ``--quick`` (the SCARA with a small
search, for CI). BLAS is limited to one thread (the timings are for one core).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import sys
import time

import numpy as np

import scara_pin
from scara_pin.identification import (
    Friction,
    design_excitation,
    estimate_model,
    parameter_vector,
    predicted_torque,
    prepare,
    record_move,
)
from scara_pin.plant import plant_preset

PAYLOADS = {"scara": 2.0, "ur5": 3.0, "panda": 1.0}


def true_plant_changes(robot: scara_pin.Robot) -> dict:
    """What the true plant changes in the realistic preset: per-link mass errors of 15-20 %, a payload, armature.

    The same changes are a scenario's ``[plant]`` table with ``preset = "realistic"``.
    """
    count = robot.body_count
    scales = tuple(1.15 + 0.05 * (i % 2) if i % 2 == 0 else 0.85 - 0.05 * ((i // 2) % 2) for i in range(count))
    return {
        "mass_scale": 1.0,
        "link_mass_scales": scales,
        "payload": {
            "mass": PAYLOADS.get(robot.name, 1.0),
            "center": [0.01, -0.02, 0.04],
            "inertia": [4e-3, 5e-3, 3e-3],
        },
        # Rotor inertia a fifth of each joint's own inertia at the neutral configuration (more, and the
        # nominal computed-torque law cannot break a light wrist's stiction before the tracking guard trips).
        "armature": tuple(
            (0.2 * np.diag(robot.mass_matrix(robot.configuration(robot.neutral_coordinates())))).tolist()
        ),
    }


def true_plant(robot: scara_pin.Robot, friction: str = "realistic"):
    """The realistic preset with per-link mass errors of 15-20 %, a payload and armature.

    ``friction="no-stribeck"``: the preset's friction with its breakaway level set to the Coulomb
    level (no Stribeck dip), everything else the same.
    """
    changes = true_plant_changes(robot)
    spec = plant_preset("realistic", robot)
    if friction == "no-stribeck":
        changes["friction"] = {**dict(spec.friction), "static": spec.friction["coulomb"]}
    return spec.with_changes(**changes).build(robot), changes["link_mass_scales"]


def relative(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.abs(estimate - truth) / np.maximum(np.abs(truth), 1e-12)


def run(name: str, evaluations: int, friction_form: str = "realistic", substeps: int = 1, periods: int = 1) -> dict:
    robot = scara_pin.load_robot(name)
    plant, scales = true_plant(robot, friction_form)
    print(
        f"\n== {name}: {robot.nv} joints; plant: link mass scales {np.round(scales, 2).tolist()}, "
        f"payload {PAYLOADS.get(name, 1.0)} kg, armature, {friction_form} friction, encoder/lag/delay, "
        f"{substeps} plant step(s) a tick",
        flush=True,
    )

    def progress(count: int, condition: float) -> None:
        if count % 500 == 0:
            print(f"   excitation search: {count} candidates, condition {condition:.1f}", flush=True)

    design = design_excitation(robot, max_evaluations=evaluations, progress=progress, periods=periods)
    held_out = design_excitation(robot, max_evaluations=20, seed=1).trajectory
    print(
        f"excitation: {design.trajectory.duration:g} s, condition {design.condition_before:.1f} -> "
        f"{design.condition_after:.1f}, {design.evaluations} candidates in {design.seconds:.1f} s; "
        f"peak effort share {np.round(design.peak_effort_share, 2).tolist()}"
    )
    started = time.perf_counter()
    log = record_move(robot, plant, design.trajectory, plant_substeps=substeps)
    validation_log = record_move(robot, plant, held_out, plant_substeps=substeps)
    print(f"recorded both moves through the control loop in {time.perf_counter() - started:.1f} s")
    started = time.perf_counter()
    result = estimate_model(robot, log, validation_log=validation_log)
    estimate_seconds = time.perf_counter() - started
    base = result.base
    friction = plant.friction
    truth = base.from_full(
        parameter_vector(plant.robot, Friction(friction.viscous, friction.coulomb, np.zeros(robot.nv)))
    )
    estimated = result.base_values
    names = [base.names[i] for i in base.independent]
    inertial = np.array([not n.startswith(("viscous", "coulomb", "offset")) for n in names])
    # Errors relative to each parameter's own size mean little for parameters near zero (an
    # off-axis first moment); those are measured against the largest of their kind instead.
    significant = np.abs(truth) > 0.05 * np.abs(truth[inertial]).max()
    errors = relative(estimated, truth)
    print(
        f"base parameters: {base.size} ({inertial.sum()} inertial and armature); estimate {estimate_seconds:.2f} s "
        f"(least squares {result.seconds['least_squares']:.2f} s, "
        f"consistent solve {result.seconds['consistent']:.2f} s)"
    )
    sig = inertial & significant
    worst = names[int(np.flatnonzero(sig)[np.argmax(errors[sig])])]
    print(
        f"  inertial base parameters >= 5 % of the largest ({sig.sum()}): median error "
        f"{100 * np.median(errors[sig]):.2f} %, max {100 * errors[sig].max():.2f} % ({worst})"
    )
    every_parameter(names, truth, estimated, result)
    for kind in ("viscous", "coulomb"):
        rows = [i for i, n in enumerate(names) if n.startswith(kind)]
        print(f"  {kind}: errors {np.round(100 * errors[rows], 2).tolist()} %")
    offsets = [i for i, n in enumerate(names) if n.startswith("offset")]
    if offsets:
        coulomb_rows = [i for i, n in enumerate(names) if n.startswith("coulomb")]
        share = np.abs(estimated[offsets]) / np.abs(truth[coulomb_rows])
        print(f"  offset (truth 0): |estimate| / Coulomb {np.round(100 * share, 2).tolist()} %")
    print("held-out torque prediction (RMS error / RMS torque, samples where the joint moves):")
    for line in result.validation.lines():
        print("  " + line)
    commanded = estimate_model(
        robot, log._replace(torque=log.commanded), validation_log=validation_log, consistent=False
    )
    bias = relative(commanded.base_values, truth)
    print(
        f"commanded instead of applied torque: inertial median error {100 * np.median(bias[sig]):.2f} % "
        f"(applied: {100 * np.median(errors[sig]):.2f} %); held-out identified "
        f"{np.round(100 * commanded.validation.identified, 2).tolist()} %"
    )
    if np.any(friction.static > friction.coulomb):
        stribeck_bias(robot, friction, names, estimated, result, validation_log)
    return {"name": name, "worst": float(result.validation.identified.max())}


def every_parameter(names: list[str], truth: np.ndarray, estimated: np.ndarray, result) -> None:
    """Every base parameter's relative error; those missing 1 % with their absolute error and std."""
    # The offsets' truth is zero: their relative error means nothing (printed apart, against Coulomb).
    nonzero = np.abs(truth) > 0
    errors = np.where(nonzero, relative(estimated, truth), 0.0)
    fit = result.weighted or result.ordinary
    print(
        f"  every base parameter of nonzero truth ({int(nonzero.sum())}): median error "
        f"{100 * np.median(errors[nonzero]):.2f} %, max {100 * errors.max():.2f} % ({names[int(np.argmax(errors))]}); "
        f"{int(np.sum(errors > 0.01))} miss 1 %"
    )
    scale = np.abs(truth).max()
    for i in np.flatnonzero(errors > 0.01):
        print(
            f"    {names[i]:<28} truth {truth[i]: .4g}, error {estimated[i] - truth[i]: .3g} "
            f"({100 * errors[i]:.1f} %, {100 * abs(truth[i]) / scale:.2g} % of the largest), "
            f"std {fit.std[i]:.3g} (error {abs(estimated[i] - truth[i]) / fit.std[i]:.1f} std)"
        )


def stribeck_bias(robot, friction, names: list[str], estimated: np.ndarray, result, validation_log) -> None:
    """What the breakaway the identified form lacks leaves: Coulomb levels and the slow samples' error."""
    coulomb = np.array([estimated[names.index(n)] for n in names if n.startswith("coulomb")])
    print("Stribeck bias: identified Coulomb vs the plant's Coulomb / breakaway [N m]:")
    for j, joint in enumerate(robot.joint_names):
        print(
            f"  {joint}: {coulomb[j]:.4g} vs {friction.coulomb[j]:.4g} / {friction.static[j]:.4g} "
            f"({100 * (coulomb[j] / friction.coulomb[j] - 1):+.2f} % of Coulomb)"
        )
    every = prepare(robot, validation_log, filter=result.data.filter, velocity_threshold=0.0)
    error = every.torque - predicted_torque(robot, result.model.parameters(), every)
    slow = np.abs(every.velocity) < 0.1
    print("held-out error, slow samples (|v| < 0.1 rad/s, dropped by the estimate) vs the rest [% of RMS torque]:")
    for j, joint in enumerate(robot.joint_names):
        moving = ~slow[:, j]
        scale = np.sqrt(np.mean(every.torque[moving, j] ** 2))
        slow_rms = np.sqrt(np.mean(error[slow[:, j], j] ** 2)) if slow[:, j].any() else np.nan
        fast_rms = np.sqrt(np.mean(error[moving, j] ** 2))
        print(
            f"  {joint}: slow {100 * slow_rms / scale:.2f} % ({int(slow[:, j].sum())} samples), "
            f"rest {100 * fast_rms / scale:.2f} %; breakaway - Coulomb is "
            f"{100 * (friction.static[j] - friction.coulomb[j]) / scale:.2f} %"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the SCARA only, a small search (CI)")
    parser.add_argument("--robots", nargs="+", default=["scara", "ur5", "panda"])
    parser.add_argument(
        "--friction",
        choices=("realistic", "no-stribeck"),
        default="realistic",
        help="the plant's friction: the realistic preset's, or the same without breakaway (static = coulomb)",
    )
    parser.add_argument(
        "--periods", type=int, default=1, help="periods of the excitation (each 10 s): more averages the noise down"
    )
    parser.add_argument(
        "--plant-substeps",
        type=int,
        default=1,
        help="plant steps per 1 ms tick (the plant's own time-stepping error shrinks with it)",
    )
    args = parser.parse_args()
    if args.plant_substeps < 1:
        parser.error(f"--plant-substeps must be a whole number >= 1, got {args.plant_substeps}")
    if args.periods < 1:
        parser.error(f"--periods must be a whole number >= 1, got {args.periods}")
    robots, evaluations = (["scara"], 300) if args.quick else (args.robots, 3000)
    outcomes = [run(name, evaluations, args.friction, args.plant_substeps, args.periods) for name in robots]
    print("\nworst held-out joint error: " + ", ".join(f"{o['name']} {100 * o['worst']:.2f} %" for o in outcomes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
