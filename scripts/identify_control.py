"""Control with the identified model: computed torque and vs-eq on a true plant, nominal URDF model vs identified.

Each arm's true plant is the one of ``scripts/identify_benchmark.py`` (link masses off by 15-20 %,
a tool payload, armature, the realistic preset's friction with its Stribeck breakaway, encoder,
actuator lag and one tick of delay). The arm is identified from a designed excitation run on that
plant through the control loop, the model is written as a model file, and each law then runs the
scenario's default move on the true plant twice: with the URDF's model, and with ``model =`` the
identified file (a scenario's ``model``, the CLI's ``--model``). Printed per arm: the held-out
torque prediction error per joint (nominal vs identified) and, per law, the largest joint
position error of both runs and their ratio (the issue's floors: ``ct`` 5x, ``vs-eq`` 1.5x).

The same with the CLI (the plant's changes as a scenario file's ``[plant]`` table)::

    scara-pin identify --config true_plant.toml --out arm.toml
    scara-pin simulate --config true_plant.toml --controller ct
    scara-pin simulate --config true_plant.toml --controller ct --model arm.toml

Run ``python scripts/identify_control.py`` (SCARA with 2 kg, UR5 with 3 kg, Panda with 1 kg) or
``--robots scara``. BLAS is limited to one thread.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from identify_benchmark import PAYLOADS, true_plant_changes

import scara_pin
from scara_pin.identification import design_excitation, estimate_model, record_move, save_model
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario

LAWS = ("ct", "vs-eq")


def errors(scenario: Scenario) -> tuple[float, float, dict, float]:
    """The largest joint position error, the largest joint's RMS error [rad or m], the gains, and TV(u) [N m]."""
    simulation = scenario.build()
    metrics = tracking_metrics(simulation.run())
    gains = {k: v for k, v in simulation.controller.parameters().items() if k != "name"}
    variation = float(np.sum(metrics.torque_total_variation))  # summed over joints: the chattering measure
    return float(np.max(metrics.max_abs_position_error)), float(np.max(metrics.rms_position_error)), gains, variation


def run(name: str, evaluations: int, folder: Path) -> dict:
    robot = scara_pin.load_robot(name)
    plant_table = {"preset": "realistic", **true_plant_changes(robot)}
    base = Scenario(robot=name, plant=plant_table)
    plant = base.plant_spec(robot).build(robot)
    print(f"\n== {name}: true plant with a {PAYLOADS.get(name, 1.0)} kg payload", flush=True)
    started = time.perf_counter()
    design = design_excitation(robot, max_evaluations=evaluations)
    held_out = design_excitation(robot, max_evaluations=20, seed=1).trajectory
    log, validation_log = record_move(robot, plant, design.trajectory), record_move(robot, plant, held_out)
    result = estimate_model(robot, log, validation_log=validation_log)
    path = save_model(result.model, folder / f"{name}.toml")
    print(
        f"identified in {time.perf_counter() - started:.1f} s (condition {design.condition_before:.1f} -> "
        f"{design.condition_after:.1f}, {result.base.size} base parameters); held-out torque prediction:"
    )
    for line in result.validation.lines():
        print("  " + line)
    ratios = {}
    for law in LAWS:
        nominal, nominal_rms, gains, nominal_tv = errors(base.with_controller(law))
        identified, identified_rms, _, identified_tv = errors(base.with_controller(law, model=str(path)))
        ratios[law] = nominal / identified
        print(
            f"{law:>6}: max position error nominal {nominal:.3e}, identified {identified:.3e}: "
            f"{ratios[law]:.1f}x closer (RMS {nominal_rms:.2e} -> {identified_rms:.2e}: "
            f"{nominal_rms / identified_rms:.1f}x); TV(u) {nominal_tv:.3g} -> {identified_tv:.3g} N m"
        )
        if law == "vs-eq":  # the default gains follow the model (its inertia sets the layer): the URDF's kept instead
            kept, kept_rms, _, _ = errors(dataclasses.replace(base, controller=law, model=str(path), gains=gains))
            print(
                f"        with the URDF model's gains kept: identified {kept:.3e}: {nominal / kept:.1f}x closer "
                f"(RMS {nominal_rms / kept_rms:.1f}x)"
            )
    return {"name": name, **ratios, "held_out": float(result.validation.identified.max())}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["scara", "ur5", "panda"])
    parser.add_argument("--evaluations", type=int, default=3000, help="the excitation search's budget")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        outcomes = [run(name, args.evaluations, Path(folder)) for name in args.robots]
    print("\nratio nominal / identified max position error:")
    for o in outcomes:
        print(f"  {o['name']}: " + ", ".join(f"{law} {o[law]:.1f}x" for law in LAWS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
