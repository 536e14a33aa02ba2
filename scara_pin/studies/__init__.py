"""Studies above single runs: a comparison grid, a Monte Carlo study, on local cores or a Dask cluster."""

from .compare import compare, grid
from .runner import DEFAULT_BATCH, close_executor, executor_for, map_tasks, run_batch, run_scenario, summary_row

__all__ = [
    "DEFAULT_BATCH",
    "close_executor",
    "compare",
    "executor_for",
    "grid",
    "map_tasks",
    "run_batch",
    "run_scenario",
    "summary_row",
]
