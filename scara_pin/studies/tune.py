"""Automatic tuning, the paper's future work: CMA-ES over a controller's gains on random plants.

The search space comes from the controller's declaration (:attr:`Controller.gains`): every
per-joint gain, as a log-multiplier of its starting value in ``[-1, 1]`` (x0.1 to x10); switching
gains are kept inside the effort room ``0.9 effort - max|G|``. The optimiser is CMA-ES (the
``cma`` package, Hansen's reference implementation), seeded.

The cost of a set of gains, over the training plants (drawn like the Monte Carlo study's, from
the tuning seed's first child sequence):

    J = p95_plants( max_j |e_j|max / e0_j ) + 0.2 median_plants( max_j TV_j / TV0_j )
        + 10 max(0, median TV ratio - 1) + 10 max saturated fraction

``e0`` and ``TV0`` are the starting gains' medians on the same plants: the first term is the 95th
percentile of the error relative to the start, the second a small reward for a smoother torque,
the third forbids buying accuracy with more torque variation, the last keeps off the limits.
Reported on held-out plants (the seed's second child sequence), never seen by the optimiser.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..controllers import CONTROLLERS
from ..errors import InvalidArgument, MissingDependency
from ..files import atomic_write
from ..scenario import Scenario
from ..tuning import dynamics_envelope
from .montecarlo import draw_plant
from .runner import DEFAULT_BATCH, batches, check_count, check_study_size, map_tasks, run_batch

__all__ = ["TuneResult", "scenario_toml", "tune"]


class TuneResult(NamedTuple):
    """What :func:`tune` found.

    Attributes:
        start: the starting gains. tuned: the best gains found.
        start_cost, tuned_cost: their costs on the training plants.
        held_out: per gains set (``"start"``, ``"tuned"``), metrics on the held-out plants:
            ``p95_max_abs_position_error`` and ``median_torque_total_variation`` per joint.
        evaluations: cost evaluations made.
    """

    start: dict[str, Any]
    tuned: dict[str, Any]
    start_cost: float
    tuned_cost: float
    held_out: dict[str, dict[str, list[float]]]
    evaluations: int


def _plant_seeds(seed: int, train: int, test: int) -> tuple[list[int], list[int]]:
    train_sequence, test_sequence = np.random.SeedSequence(seed).spawn(2)
    return (
        [int(s.generate_state(1)[0]) for s in train_sequence.spawn(train)],
        [int(s.generate_state(1)[0]) for s in test_sequence.spawn(test)],
    )


def _run_on_plants(task: tuple[dict[str, Any], dict[str, Any], list[int]]) -> list[dict[str, Any]]:
    """One candidate on a batch of random plants, in lockstep (top-level: it is pickled)."""
    from ..scenario import scenario_from_dict

    data, gains, run_seeds = task
    base = scenario_from_dict(data, origin="tuning scenario")
    robot = base.load_robot()
    cells = [dataclasses.replace(base, gains=gains, plant=draw_plant(base, seed, robot)) for seed in run_seeds]
    return run_batch([cell.as_dict() for cell in cells], robot)


def _evaluate(
    base: Scenario, candidates: Sequence[dict], seeds: Sequence[int], executor, batch: int = DEFAULT_BATCH
) -> list[list[dict]]:
    """Each candidate's rows on the plants of ``seeds`` (a candidate's plants in batches of ``batch``)."""
    data = base.as_dict()
    groups = batches(list(seeds), batch)
    tasks = [(data, gains, group) for gains in candidates for group in groups]
    rows = [row for chunk in map_tasks(_run_on_plants, tasks, executor) for row in chunk]
    return [rows[i * len(seeds) : (i + 1) * len(seeds)] for i in range(len(candidates))]


def _cost(rows: Sequence[dict], error_scale: np.ndarray, variation_scale: np.ndarray) -> float:
    error = np.array([r["max_abs_position_error"] for r in rows]) / error_scale
    variation = np.array([r["torque_total_variation"] for r in rows]) / variation_scale
    saturated = max(max(r["saturated_fraction"]) for r in rows)
    ratio = float(np.median(variation.max(axis=1)))
    return float(np.percentile(error.max(axis=1), 95) + 0.2 * ratio + 10.0 * max(0.0, ratio - 1.0) + 10.0 * saturated)


def _summary(rows: Sequence[dict]) -> dict[str, list[float]]:
    return {
        "p95_max_abs_position_error": np.percentile([r["max_abs_position_error"] for r in rows], 95, axis=0).tolist(),
        "median_torque_total_variation": np.median([r["torque_total_variation"] for r in rows], axis=0).tolist(),
    }


def tune(
    base: Scenario,
    *,
    seed: int = 0,
    train_plants: int = 8,
    test_plants: int = 16,
    iterations: int = 12,
    population: int = 8,
    executor: concurrent.futures.Executor | None = None,
    progress: Callable[[int, float], None] | None = None,
    batch: int = DEFAULT_BATCH,
) -> TuneResult:
    """Tune ``base.controller``'s gains, starting from ``base``'s (defaults plus overrides).

    A candidate's plants run in lockstep batches of up to ``batch``.

    Raises:
        MissingDependency: the ``cma`` package is not installed.
        InvalidArgument: counts that are not whole numbers >= 1 (population >= 2), a seed < 0, a
            scenario that does not build, sizes past the memory, a controller without per-joint gains.
    """
    try:
        import cma
    except ImportError:
        raise MissingDependency("tuning needs the cma package; pip install 'scara_pin[study]'") from None
    for name, value in (
        ("train_plants", train_plants),
        ("test_plants", test_plants),
        ("iterations", iterations),
        ("batch", batch),
    ):
        check_count(name, value)
    check_count("population", population, minimum=2)  # CMA-ES ranks candidates: one cannot be ranked
    check_count("seed", seed, minimum=0)
    if not isinstance(base, Scenario):
        raise InvalidArgument(f"base must be a Scenario, got {type(base).__name__}")
    # The rows of one generation (the largest set kept at once) and a batch's logs, before any run.
    check_study_size([base], min(batch, max(train_plants, test_plants)), population * train_plants + 2 * test_plants)
    robot = base.controller_robot()  # the gains start from the rules on the controller's model
    reference = base.trajectory(robot)
    start = {k: v for k, v in base.build_controller(robot, reference).parameters().items() if k != "name"}
    declared = {g.name: g for g in CONTROLLERS[base.controller].gains}
    names = [name for name in start if not declared[name].flag]
    if not names:
        raise InvalidArgument(f"controller '{base.controller}' has no per-joint gains to tune")
    nv = robot.nv
    origin = np.concatenate([np.asarray(start[name], dtype=float) for name in names])
    envelope = dynamics_envelope(robot, reference)
    room = 0.9 * np.asarray(robot.effort_limit) - envelope.max_gravity

    def gains_of(theta: np.ndarray) -> dict[str, Any]:
        values = origin * 10.0 ** np.clip(theta, -1.0, 1.0)
        out = dict(start)
        for k, name in enumerate(names):
            chunk = values[k * nv : (k + 1) * nv]
            if name == "switching_gain":
                chunk = np.minimum(chunk, room)
            if declared[name].allow_zero and np.all(origin[k * nv : (k + 1) * nv] == 0):
                chunk = np.zeros(nv)  # a zero start (an ideal relay) stays zero: no scale to search
            out[name] = chunk.tolist()
        return out

    train, test = _plant_seeds(seed, train_plants, test_plants)
    (start_rows,) = _evaluate(base, [start], train, executor, batch)
    error_scale = np.maximum(np.median([r["max_abs_position_error"] for r in start_rows], axis=0), 1e-12)
    variation_scale = np.maximum(np.median([r["torque_total_variation"] for r in start_rows], axis=0), 1e-9)
    start_cost = _cost(start_rows, error_scale, variation_scale)
    strategy = cma.CMAEvolutionStrategy(
        np.zeros(origin.size), 0.3, {"seed": seed + 1, "popsize": population, "bounds": [-1.0, 1.0], "verbose": -9}
    )
    best_theta, best_cost, evaluations = np.zeros(origin.size), start_cost, 1
    for iteration in range(iterations):
        thetas = strategy.ask()
        candidates = [gains_of(np.asarray(theta)) for theta in thetas]
        costs = [
            _cost(rows, error_scale, variation_scale) for rows in _evaluate(base, candidates, train, executor, batch)
        ]
        evaluations += len(costs)
        strategy.tell(thetas, costs)
        k = int(np.argmin(costs))
        if costs[k] < best_cost:
            best_theta, best_cost = np.asarray(thetas[k]), costs[k]
        if progress is not None:
            progress(iteration, best_cost)
    tuned = gains_of(best_theta)
    held_start, held_tuned = _evaluate(base, [start, tuned], test, executor, batch)
    held_out = {"start": _summary(held_start), "tuned": _summary(held_tuned)}
    return TuneResult(start, tuned, start_cost, best_cost, held_out, evaluations)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    return repr(float(value)) if isinstance(value, float) else str(value)


def scenario_toml(base: Scenario, gains: dict[str, Any], comment: str = "") -> str:
    """A scenario file that ``simulate --config`` runs: ``base`` with ``gains``."""
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [
        f"robot = {_toml_value(base.robot)}",
        f"controller = {_toml_value(base.controller)}",
        f"control_period = {_toml_value(base.control_period)}",
        f"hold = {_toml_value(base.hold)}",
    ]
    locked = base.locked_joints
    if locked is not None:
        lines.append(f"locked_joints = {_toml_value(dict(locked) if isinstance(locked, dict) else list(locked))}")
    reference = {k: v for k, v in base.as_dict()["reference"].items() if v is not None}  # plain data
    lines.append("\n[reference]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in reference.items()]
    if base.plant:
        lines.append("\n[plant]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in base.plant.items()]
    lines.append("\n[gains]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in gains.items()]
    return "\n".join(lines) + "\n"


def write_scenario(path: str | Path, text: str) -> Path:
    """Write a scenario file completely or not at all."""
    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise InvalidArgument(f"--out must end in .toml, got '{path}'")

    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(path, write)
