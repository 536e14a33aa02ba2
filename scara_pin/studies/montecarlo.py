"""Monte Carlo robustness study: N seeded random plants, every controller on the same plants.

Run ``r`` of a study seeded ``S`` draws its plant from ``numpy.random.SeedSequence(S).spawn(N)[r]``
alone, so a run's plant depends on ``(S, r)`` only: the same seed gives the same numbers with one
worker, K workers or a Dask cluster, in any batch grouping. Each run's seed also seeds its sensor
noise, so identical tasks never occur (Dask would otherwise deduplicate them).

What is drawn (:data:`RANGES`, uniform): each body's mass and, independently, its rotational
inertia times 0.8-1.2 (model error of +-20 %, inside the +-30 % the gains cover); a payload at
the tool of 0-10 % of the arm's moving mass; and the friction of the base plant (the preset's,
e.g. ``realistic``) times 0.5-1.5, or, on an ideal base, no friction.

The draws compose with the base plant the scenario configures (its preset and ``[plant]`` table,
the plant flags): the drawn link scales multiply the base's, the drawn payload mass is added to
the base's payload at its centre (at the tool frame when there is none; the base's own inertia
is kept), the friction scale multiplies the base's friction (``"urdf"`` friction included), and
the base's actuator lag, encoder, noise, velocity filter, delay, armature and mass scale stay as
they are. The one thing replaced is the sensor noise seed: each run's own.

Runs are grouped into tasks of ``batch`` runs (default :data:`~scara_pin.studies.runner.DEFAULT_BATCH`);
a task runs each controller on its runs' plants as one lockstep batch
(:class:`~scara_pin.simulation.BatchSimulation`), whose members are bit for bit the runs alone, so
the rows do not depend on the batch size or the workers. Results come back in run order.
"""

from __future__ import annotations

import concurrent.futures
import csv
import io
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidArgument, MissingDependency
from ..files import atomic_write
from ..scenario import Scenario
from .runner import DEFAULT_BATCH, batches, check_controllers, check_count, check_study_size, map_tasks, run_batch

__all__ = ["DEFAULT_BATCH", "RANGES", "check_rows_output", "draw_plant", "montecarlo", "summarise", "write_rows"]

RANGES = {
    "link_mass_scale": (0.8, 1.2),
    "link_inertia_scale": (0.8, 1.2),
    "payload_fraction": (0.0, 0.1),
    "friction_scale": (0.5, 1.5),
}
"""Uniform ranges of the drawn plant parameters (see the module docstring)."""

METRICS = (
    "max_abs_position_error",
    "max_abs_velocity_error",
    "rms_position_error",
    "max_abs_torque",
    "torque_total_variation",
    "saturated_fraction",
)
"""Per-joint metrics of a row (lists), summarised and written per joint."""

TOOL_METRICS = ("tool_max_position_error_mm", "tool_max_orientation_error_mrad")
"""The tool frame's metrics of a row (numbers), summarised and written beside the joints'."""


def run_seeds(seed: int, runs: int) -> list[int]:
    """Each run's own seed, from the study's."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(runs)]


def draw_plant(base: Scenario, run_seed: int, robot=None) -> dict[str, Any]:
    """The ``[plant]`` table of one random plant around ``base``'s (``robot``: its model, if loaded)."""
    robot = base.load_robot() if robot is None else robot
    spec = base.plant_spec(robot)
    rng = np.random.default_rng(run_seed)
    bodies = robot.body_count
    mass_scales = rng.uniform(*RANGES["link_mass_scale"], bodies)
    inertia_scales = rng.uniform(*RANGES["link_inertia_scale"], bodies)
    moving_mass = float(sum(inertia.mass for inertia in robot.model.inertias[1:]))
    payload = float(rng.uniform(*RANGES["payload_fraction"]) * moving_mass)
    friction_scale = float(rng.uniform(*RANGES["friction_scale"]))
    plant = dict(base.plant)
    base_masses = np.ones(bodies) if spec.link_mass_scales is None else np.asarray(spec.link_mass_scales)
    base_inertias = base_masses if spec.link_inertia_scales is None else np.asarray(spec.link_inertia_scales)
    plant["link_mass_scales"] = tuple((mass_scales * base_masses).tolist())
    plant["link_inertia_scales"] = tuple((inertia_scales * base_inertias).tolist())
    base_payload = dict(spec.payload or {})
    plant["payload"] = {**base_payload, "mass": float(base_payload.get("mass", 0.0)) + payload}
    friction = spec.friction
    if friction == "urdf":  # the URDF's <dynamics damping friction>, scaled like any other table
        friction = {"viscous": tuple(robot.joint_damping.tolist()), "coulomb": tuple(robot.joint_friction.tolist())}
    if isinstance(friction, Mapping):
        plant["friction"] = {key: _scaled(key, value, friction_scale, robot.nv) for key, value in friction.items()}
    plant["seed"] = run_seed % 2**31
    return plant


def _scaled(key: str, value, scale: float, nv: int):
    """A friction parameter times ``scale`` (the Stribeck velocity is a speed, not a level: kept)."""
    if key in ("stribeck_velocity", "coupled"):
        return value
    return tuple((scale * np.asarray(value, dtype=float) * np.ones(nv)).tolist())


def _run_batch(task: tuple[dict[str, Any], list[str], list[tuple[int, int]]]) -> list[dict[str, Any]]:
    """One task: every controller on a batch of runs' plants, in lockstep (a top-level function: it is pickled)."""
    from ..scenario import scenario_from_dict

    data, controllers, runs = task
    base = scenario_from_dict(data, origin="study scenario")
    robot = base.load_robot()  # once per task: every cell has the same robot and locks
    plants = [draw_plant(base, run_seed, robot) for _, run_seed in runs]
    by_controller = {
        controller: run_batch([base.with_controller(controller, plant=plant).as_dict() for plant in plants], robot)
        for controller in controllers
    }
    return [
        {"controller": controller, "run": run, "run_seed": run_seed, **by_controller[controller][index]}
        for index, (run, run_seed) in enumerate(runs)
        for controller in controllers
    ]


def montecarlo(
    base: Scenario,
    controllers: Sequence[str],
    runs: int,
    seed: int,
    *,
    executor: concurrent.futures.Executor | None = None,
    batch: int = DEFAULT_BATCH,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, Any]]:
    """Every controller on ``runs`` random plants; rows in (run, controller) order.

    Every input is checked before any run: the controllers (a non-empty list of distinct names),
    the counts, the seed (>= 0), every controller's scenario (it builds), and the memory the
    batches' logs and the rows need.

    Raises:
        InvalidArgument: any of these.
    """
    controllers = check_controllers(controllers)
    check_count("runs", runs)
    check_count("seed", seed, minimum=0)
    check_count("batch", batch)
    check_study_size([base.with_controller(name) for name in controllers], min(batch, runs), runs * len(controllers))
    seeds = list(enumerate(run_seeds(seed, runs)))
    data = base.as_dict()
    tasks = [(data, list(controllers), group) for group in batches(seeds, batch)]

    def finished(index: int) -> None:
        if progress is not None:
            progress(len(tasks[index][2]))

    chunks = map_tasks(_run_batch, tasks, executor, progress=finished)
    return [row for chunk in chunks for row in chunk]


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per controller and metric: ``median``, ``p95`` and ``max`` over runs, per joint (the tool's: one number)."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for controller in dict.fromkeys(row["controller"] for row in rows):
        mine = [row for row in rows if row["controller"] == controller]
        out[controller] = {}
        for metric in METRICS:
            values = np.array([row[metric] for row in mine], dtype=float)
            out[controller][metric] = {
                "median": np.median(values, axis=0).tolist(),
                "p95": np.percentile(values, 95, axis=0).tolist(),
                "max": values.max(axis=0).tolist(),
            }
        for metric in TOOL_METRICS:
            if all(metric in row for row in mine):
                numbers = np.array([row[metric] for row in mine], dtype=float)
                out[controller][metric] = {
                    "median": float(np.median(numbers)),
                    "p95": float(np.percentile(numbers, 95)),
                    "max": float(numbers.max()),
                }
    return out


def _flat(rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[Any]]]:
    """One column per scalar and per joint of each metric, then the tool's."""
    joints = rows[0]["joint_names"]
    tool = [m for m in TOOL_METRICS if all(m in row for row in rows)]
    columns = ["controller", "run", "run_seed"] + [f"{m}_{j}" for m in METRICS for j in joints] + tool
    table = [
        [row["controller"], row["run"], row["run_seed"], *(x for m in METRICS for x in row[m]), *(row[m] for m in tool)]
        for row in rows
    ]
    return columns, table


ROW_FORMATS = (".csv", ".parquet")
"""The file formats of :func:`write_rows`, by extension."""


def check_rows_output(path: str | Path, option: str = "--out") -> Path:
    """Before the study: ``path`` has a known extension, its writer is installed, its folder takes a file.

    Raises:
        InvalidArgument: another extension, or a path that cannot be written.
        MissingDependency: Parquet without pyarrow.
    """
    from ..files import check_writable

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in ROW_FORMATS:
        raise InvalidArgument(f"{option} must end in .csv or .parquet, got '{path}'")
    if suffix == ".parquet":
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise MissingDependency("Parquet needs pyarrow; pip install pyarrow (or write .csv)") from None
    return check_writable(path, option)


def write_rows(rows: Sequence[dict[str, Any]], path: str | Path, settings: dict[str, Any]) -> Path:
    """The rows as CSV (settings in a ``#`` header line) or Parquet (settings in the schema metadata).

    Raises:
        InvalidArgument: another extension.
        MissingDependency: Parquet without pyarrow.
    """
    path = Path(path)
    columns, table = _flat(rows)
    if path.suffix.lower() == ".csv":

        def write(tmp: str) -> None:
            buffer = io.StringIO()
            buffer.write(f"# scara_pin montecarlo {json.dumps(settings)}\n")
            writer = csv.writer(buffer)
            writer.writerow(columns)
            writer.writerows(table)
            Path(tmp).write_text(buffer.getvalue(), encoding="utf-8")

        return atomic_write(path, write)
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise MissingDependency("Parquet needs pyarrow; pip install pyarrow (or write .csv)") from None
        arrays = {name: [row[i] for row in table] for i, name in enumerate(columns)}
        frame = pa.table(arrays).replace_schema_metadata({"scara_pin_montecarlo": json.dumps(settings)})
        return atomic_write(path, lambda tmp: pq.write_table(frame, tmp))
    raise InvalidArgument(f"--out must end in .csv or .parquet, got '{path}'")


def p95_of_worst_joint(summary: dict, controller: str, metric: str = "max_abs_position_error") -> float:
    """The 95th percentile of ``metric`` on the worst joint, for one controller."""
    return float(max(summary[controller][metric]["p95"]))


def finite(rows: Sequence[dict[str, Any]]) -> bool:
    """Every metric of every row is finite (no diverged run slipped through)."""
    return all(math.isfinite(x) for row in rows for m in METRICS for x in row[m]) and all(
        math.isfinite(row[m]) for row in rows for m in TOOL_METRICS if m in row
    )
