"""A grid of scenarios: controllers x speed scales x plant mass scales, on one robot, move and plant preset.

Every cell is the same scenario but for the controller (with its default gains, or the base
scenario's gains for the base scenario's own controller), the speed scale of the move (its time
law run that many times as fast; the gains stay those of the move as planned) and the plant's
mass scale; the model in the controller stays nominal. Rows carry ``controller``, ``speed_scale``,
``mass_scale``, ``plant`` and the metric keys of ``simulate --json``. A controller's cells at one
speed differ only in their plant, so they run in lockstep batches of up to ``batch`` cells (the
rows are those of the cells run alone).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from ..errors import InvalidArgument
from ..robot import is_real_number
from ..scenario import Scenario
from ..trajectories.scaled import MAX_SPEED_SCALE
from .runner import DEFAULT_BATCH, batches, check_controllers, check_count, check_study_size, map_tasks, run_batch

__all__ = ["compare", "grid"]


def grid(
    base: Scenario,
    controllers: Sequence[str],
    mass_scales: Sequence[float],
    speed_scales: Sequence[float] | None = None,
) -> list[Scenario]:
    """The scenarios of the grid: controller-major, then speed, then mass.

    ``speed_scales``: ``None`` keeps the base scenario's ``reference.speed_scale``.

    Raises:
        InvalidArgument: no, unknown or repeated controllers, or a mass or speed scale that is not a finite number > 0.
    """
    controllers = check_controllers(controllers)
    if isinstance(mass_scales, str) or not isinstance(mass_scales, Sequence):
        raise InvalidArgument(f"mass scales must be a list of finite numbers > 0, got {mass_scales!r}")
    bad = [m for m in mass_scales if not (is_real_number(m) and math.isfinite(m) and m > 0)]
    if bad or not mass_scales:
        raise InvalidArgument(f"mass scales must be a non-empty list of finite numbers > 0, got {list(mass_scales)}")
    speeds = [base.reference.speed_scale] if speed_scales is None else list(speed_scales)
    bad = [s for s in speeds if not (is_real_number(s) and math.isfinite(s) and 0 < s <= MAX_SPEED_SCALE)]
    if bad or not speeds:
        raise InvalidArgument(
            f"speed scales must be finite numbers > 0 and <= {MAX_SPEED_SCALE:g} (1 = the move as planned), "
            f"got {speeds}"
        )
    cells = []
    for controller in controllers:
        for speed in speeds:
            reference = dataclasses.replace(base.reference, speed_scale=float(speed))
            for mass in mass_scales:
                cells.append(base.with_controller(controller, mass_scale=float(mass), reference=reference))
    return cells


def compare(
    base: Scenario,
    controllers: Sequence[str],
    mass_scales: Sequence[float],
    executor: concurrent.futures.Executor | None = None,
    batch: int = DEFAULT_BATCH,
    speed_scales: Sequence[float] | None = None,
) -> list[dict[str, Any]]:
    """Run the grid; one row per cell, in the grid's order (a controller's cells at one speed in batches of ``batch``).

    Every input is checked before any run (see :func:`grid`; each controller's scenario builds, and
    the batches' logs and the rows fit in memory).
    """
    cells = grid(base, controllers, mass_scales, speed_scales)
    per_controller = len(mass_scales)
    check_count("batch", batch)
    check_study_size(cells[::per_controller], min(batch, per_controller), len(cells))
    tasks = [
        group
        for start in range(0, len(cells), per_controller)
        for group in batches([cell.as_dict() for cell in cells[start : start + per_controller]], batch)
    ]
    rows = [row for chunk in map_tasks(run_batch, tasks, executor) for row in chunk]
    plant = base.plant.get("preset", "ideal") + (" (changed)" if set(base.plant) - {"preset"} else "")
    return [
        {
            "controller": cell.controller,
            "speed_scale": cell.reference.speed_scale,
            "mass_scale": cell.mass_scale,
            "plant": plant,
            **row,
        }
        for cell, row in zip(cells, rows, strict=True)
    ]
