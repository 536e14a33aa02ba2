"""A grid of scenarios: controllers x plant mass scales, on one robot, move and plant preset.

Every cell is the same scenario but for the controller (with its default gains, or the base
scenario's gains for the base scenario's own controller) and the plant's mass scale; the model in
the controller stays nominal. Rows carry ``controller``, ``mass_scale``, ``plant`` and the metric
keys of ``simulate --json``. A controller's cells differ only in their plant, so they run in
lockstep batches of up to ``batch`` cells (the rows are those of the cells run alone).
"""

from __future__ import annotations

import concurrent.futures
import math
from collections.abc import Sequence
from typing import Any

from ..errors import InvalidArgument
from ..robot import is_real_number
from ..scenario import Scenario
from .runner import DEFAULT_BATCH, batches, check_controllers, check_count, check_study_size, map_tasks, run_batch

__all__ = ["compare", "grid"]


def grid(base: Scenario, controllers: Sequence[str], mass_scales: Sequence[float]) -> list[Scenario]:
    """The scenarios of the grid, controller-major.

    Raises:
        InvalidArgument: no, unknown or repeated controllers, or a mass scale that is not a finite number > 0.
    """
    controllers = check_controllers(controllers)
    if isinstance(mass_scales, str) or not isinstance(mass_scales, Sequence):
        raise InvalidArgument(f"mass scales must be a list of finite numbers > 0, got {mass_scales!r}")
    bad = [m for m in mass_scales if not (is_real_number(m) and math.isfinite(m) and m > 0)]
    if bad or not mass_scales:
        raise InvalidArgument(f"mass scales must be a non-empty list of finite numbers > 0, got {list(mass_scales)}")
    cells = []
    for controller in controllers:
        for mass in mass_scales:
            cells.append(base.with_controller(controller, mass_scale=float(mass)))
    return cells


def compare(
    base: Scenario,
    controllers: Sequence[str],
    mass_scales: Sequence[float],
    executor: concurrent.futures.Executor | None = None,
    batch: int = DEFAULT_BATCH,
) -> list[dict[str, Any]]:
    """Run the grid; one row per cell, in the grid's order (a controller's cells in batches of ``batch``).

    Every input is checked before any run (see :func:`grid`; each controller's scenario builds, and
    the batches' logs and the rows fit in memory).
    """
    cells = grid(base, controllers, mass_scales)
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
        {"controller": cell.controller, "mass_scale": cell.mass_scale, "plant": plant, **row}
        for cell, row in zip(cells, rows, strict=True)
    ]
