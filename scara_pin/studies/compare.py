"""A grid of scenarios: controllers x plant mass scales, on one robot, move and plant preset.

Every cell is the same scenario but for the controller (with its default gains, or the base
scenario's gains for the base scenario's own controller) and the plant's mass scale; the model in
the controller stays nominal. Rows carry ``controller``, ``mass_scale``, ``plant`` and the metric
keys of ``simulate --json``. A controller's cells differ only in their plant, so they run in
lockstep batches of up to ``batch`` cells (the rows are those of the cells run alone).
"""

from __future__ import annotations

import concurrent.futures
from collections.abc import Sequence
from typing import Any

from ..controllers import CONTROLLERS
from ..errors import InvalidArgument
from ..robot import is_real_number
from ..scenario import Scenario
from .runner import DEFAULT_BATCH, batches, map_tasks, run_batch

__all__ = ["compare", "grid"]


def grid(base: Scenario, controllers: Sequence[str], mass_scales: Sequence[float]) -> list[Scenario]:
    """The scenarios of the grid, controller-major.

    Raises:
        InvalidArgument: an unknown controller or a mass scale that is not a number > 0.
    """
    unknown = [name for name in controllers if name not in CONTROLLERS]
    if unknown or not controllers:
        raise InvalidArgument(f"unknown controllers {unknown}; known: {', '.join(CONTROLLERS)}")
    bad = [m for m in mass_scales if not (is_real_number(m) and m > 0)]
    if bad or not mass_scales:
        raise InvalidArgument(f"mass scales must be numbers > 0, got {list(mass_scales)}")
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
    """Run the grid; one row per cell, in the grid's order (a controller's cells in batches of ``batch``)."""
    cells = grid(base, controllers, mass_scales)
    per_controller = len(mass_scales)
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
