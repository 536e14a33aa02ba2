"""One run as a pure function of plain data, and many runs spread over any executor.

A study's unit of work is :func:`run_scenario`: scenario data in, a row of metrics out (plain
lists and numbers), so it can be shipped to a process or a Dask worker and reproduced from its
inputs. :func:`run_batch` does the same for scenarios that differ only in their plant, in one
lockstep batch (:class:`~scara_pin.simulation.BatchSimulation`): the same rows, bit for bit, but
for ``wall_time_s``, which is the batch's time per member.
:func:`map_tasks` runs tasks on a :class:`concurrent.futures.Executor` (a local process
pool by default, ``distributed.Client(address).get_executor()`` for a cluster) and returns the
results in the tasks' order, whatever order they finish in.
"""

from __future__ import annotations

import concurrent.futures
import math
import multiprocessing
import numbers
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

from ..errors import ClusterError, InvalidArgument, MissingDependency

__all__ = [
    "CLUSTER_TIMEOUT",
    "DEFAULT_BATCH",
    "batches",
    "check_controllers",
    "check_count",
    "check_scheduler_address",
    "check_study_size",
    "close_executor",
    "executor_for",
    "map_tasks",
    "run_batch",
    "run_scenario",
    "summary_row",
]

DEFAULT_BATCH = 32
"""Plants per lockstep batch in the studies: past ~32 members the per-tick numpy work is
amortised (the model calls are then most of a member's cost), and 256 runs still make 8 tasks
per controller to spread over workers."""


def summary_row(result, metrics, tool=None) -> dict[str, Any]:
    """The metric keys of ``simulate --json`` for one result (``tool``: its :class:`~scara_pin.metrics.ToolMetrics`)."""
    row: dict[str, Any] = {
        "robot": result.robot,
        "controller": result.controller,
        "joint_names": list(result.joint_names),
        "control_period": result.control_period,
        "effort_limit": result.effort_limit.tolist(),
        "parameters": result.parameters,
        "sim_time_s": result.sim_time_s,
        "wall_time_s": result.wall_time_s,
        "reference_duration": result.metadata.get("reference_duration"),
        "joint_limit_violations": [v._asdict() for v in result.joint_limit_violations],
    }
    row.update(metrics.as_dict())
    if tool is not None:
        row.update(tool.as_dict())
    return row


def run_scenario(data: dict[str, Any], robot=None) -> dict[str, Any]:
    """Build and run the scenario described by ``data`` (:meth:`Scenario.as_dict`); its row of metrics.

    ``robot``: the scenario's model, already loaded (see :meth:`Scenario.build`).
    """
    from ..scenario import scenario_from_dict

    scenario = scenario_from_dict(data, origin="study scenario")
    simulation = scenario.build(robot)
    return _rows([simulation.run()], simulation.controller.robot, scenario.tool_frame)[0]


def run_batch(datas: Sequence[dict[str, Any]], robot=None) -> list[dict[str, Any]]:
    """Scenarios that differ only in their plant, run in one lockstep batch; a row each, in order.

    ``robot``: the scenarios' model, already loaded.
    """
    from ..scenario import build_batch, scenario_from_dict

    cells = [scenario_from_dict(data, origin="study scenario") for data in datas]
    simulation = build_batch(cells, robot)
    return _rows(simulation.run(), simulation.controller.robot, cells[0].tool_frame)


def _rows(results, robot, tool_frame: str | None) -> list[dict[str, Any]]:
    """The results' rows: joint metrics and the tool's (by forward kinematics on ``robot``)."""
    import dataclasses

    from ..metrics import tool_metrics, tool_paths, tracking_metrics

    rows = []
    for result, path in zip(results, tool_paths(results, robot, tool_frame), strict=True):
        result = dataclasses.replace(result, tool=path)
        rows.append(summary_row(result, tracking_metrics(result), tool_metrics(result)))
    return rows


def check_controllers(controllers) -> list[str]:
    """The study's controllers: a non-empty list of distinct registered names.

    Raises:
        InvalidArgument: not a list of names, empty (it never means "all"), unknown or repeated names.
    """
    from ..controllers import CONTROLLERS

    known = ", ".join(CONTROLLERS)
    if isinstance(controllers, str) or not isinstance(controllers, Sequence):
        raise InvalidArgument(f"controllers must be a list of names from {known}; got {controllers!r}")
    names = list(controllers)
    if not names:
        raise InvalidArgument(f"controllers is empty: name at least one of {known}")
    unknown = [name for name in names if not isinstance(name, str) or name not in CONTROLLERS]
    if unknown:
        raise InvalidArgument(f"unknown controllers {unknown}; known: {known}")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise InvalidArgument(f"controllers {repeated} given more than once")
    return names


def check_count(name: str, value, minimum: int = 1) -> int:
    """A whole number >= ``minimum`` (never a bool or a float), or InvalidArgument naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InvalidArgument(f"{name} must be a whole number >= {minimum}, got {value!r}")
    return value


ROW_BYTES = 4096
"""Memory allowed per study row [bytes], plus :data:`ROW_JOINT_BYTES` per joint: about twice what a
row takes as Python objects (measured 4.2 kB for the 2-joint SCARA, 5.6 kB for the 7-joint Panda),
for the copies the summary and the outputs make."""

ROW_JOINT_BYTES = 1024


def check_study_size(cells: Sequence[Any], members: int, rows: int) -> None:
    """Before any work: every cell builds (its checks, its gains), and its batches and rows fit in memory.

    Args:
        cells: one scenario per distinct simulation set-up of the study (e.g. one per controller).
        members: the largest lockstep batch a task runs.
        rows: the rows the study keeps.

    Raises:
        InvalidArgument: a batch's logs or the rows need more than half of this machine's memory
            (the message gives the sizes); or any error a cell's build raises.
    """
    from ..simulation import physical_memory, tick_count

    robot = cells[0].load_robot()
    for cell in cells:
        simulation = cell.build(robot)
        tick_count(simulation.duration, simulation.control_period, robot, members)
    needed = rows * (ROW_BYTES + ROW_JOINT_BYTES * robot.nv)
    available = physical_memory()
    if needed > 0.5 * available:
        raise InvalidArgument(
            f"the study keeps {rows} rows, about {needed / 2**30:.3g} GiB, more than half of this machine's "
            f"{available / 2**30:.3g} GiB: fewer runs or controllers"
        )


def batches(items: Sequence[Any], size: int) -> list[list[Any]]:
    """``items`` in consecutive groups of ``size`` (the last may be shorter).

    Raises:
        InvalidArgument: ``size`` is not a whole number >= 1.
    """
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise InvalidArgument(f"batch must be a whole number >= 1, got {size!r}")
    return [list(items[start : start + size]) for start in range(0, len(items), size)]


CLUSTER_TIMEOUT = 20.0
"""[s] How long a study waits to reach a Dask scheduler, and for a worker when its cluster has none
(the workers were lost, or none ever joined), before it ends with one line (``--cluster-timeout``)."""


def check_scheduler_address(address) -> str:
    """A Dask scheduler address: ``[scheme://]host:port`` with a known scheme and a port in 1-65535.

    Raises:
        InvalidArgument: empty, malformed, an unknown scheme or port (the message says which).
    """
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import backends

    if not isinstance(address, str) or not address.strip():
        raise InvalidArgument(f"--scheduler must be an address like tcp://host:8786, got {address!r}")
    address = address.strip()
    try:
        scheme, location = parse_address(address, strict=False)
        host, port = parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise InvalidArgument(f"--scheduler '{address}' is not an address like tcp://host:8786: {exc}") from None
    if scheme not in backends:
        raise InvalidArgument(f"--scheduler '{address}': unknown scheme '{scheme}'; known: {', '.join(backends)}")
    if not host or not 0 < int(port) < 65536:
        raise InvalidArgument(f"--scheduler '{address}' needs a host and a port in 1-65535")
    return address if "://" in address else f"tcp://{address}"


def executor_for(
    workers: int | None = None, scheduler: str | None = None, *, cluster_timeout: float = CLUSTER_TIMEOUT
) -> concurrent.futures.Executor:
    """A process pool of ``workers`` (default: all cores), or a Dask cluster's executor.

    Args:
        workers: local processes, >= 1.
        scheduler: the address of an existing Dask scheduler (``tcp://host:8786``); then the
            study runs on that cluster's workers through ``Client.get_executor()``.
        cluster_timeout: [s] > 0: the time allowed to reach the scheduler, and later (in
            :func:`map_tasks`) for a worker to be there while tasks wait.

    Raises:
        MissingDependency: a scheduler is given but Dask's distributed is not installed.
        InvalidArgument: ``workers`` is not a whole number >= 1, a malformed address or timeout.
        ClusterError: the scheduler cannot be reached within ``cluster_timeout``.
    """
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise MissingDependency("Dask distributed is not installed; pip install 'scara_pin[study]'") from None
        number = isinstance(cluster_timeout, numbers.Real) and not isinstance(cluster_timeout, bool)
        if not (number and math.isfinite(cluster_timeout) and cluster_timeout > 0):
            raise InvalidArgument(f"cluster timeout must be a finite number > 0 [s], got {cluster_timeout!r}")
        address = check_scheduler_address(scheduler)
        try:
            client = Client(address, set_as_default=False, timeout=cluster_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise ClusterError(
                f"cannot reach the Dask scheduler at {address} within {cluster_timeout:g} s: {reason}"
            ) from None
        executor = client.get_executor()
        executor._scara_pin_client = client  # type: ignore[attr-defined]  # closed with the executor
        executor._scara_pin_timeout = float(cluster_timeout)  # type: ignore[attr-defined]
        return executor
    count = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InvalidArgument(f"workers must be a whole number >= 1, got {workers!r}")
    # One process per core, each single-threaded: BLAS threads in every worker would oversubscribe.
    for variable in _THREAD_VARIABLES:
        os.environ.setdefault(variable, "1")
    return concurrent.futures.ProcessPoolExecutor(max_workers=count, mp_context=multiprocessing.get_context("spawn"))


_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def map_tasks(
    function: Callable[[Any], Any],
    tasks: Sequence[Any],
    executor: concurrent.futures.Executor | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[Any]:
    """``[function(task) for task in tasks]``, computed on ``executor`` (here, in order, if None).

    ``progress(index)`` is called as each task finishes, with the task's index.

    On a Dask cluster a worker lost mid-study is Dask's to recover from: its tasks run again on
    the others (a task that took down ``distributed.scheduler.allowed-failures`` workers is given
    up). When the cluster has had no worker for the executor's cluster timeout while tasks wait,
    or its scheduler has been lost for that time, the study ends with a :class:`~scara_pin.errors.ClusterError`
    naming the lost workers and the unfinished tasks. Any failure or interrupt cancels every
    task not finished.

    Raises:
        ClusterError: a local worker process died, Dask gave a task up, or the cluster lost its
            workers or its scheduler.
    """
    if executor is None:
        out = []
        for index, task in enumerate(tasks):
            out.append(function(task))
            if progress is not None:
                progress(index)
        return out
    watch = _ClusterWatch(executor)  # the workers there before any task could take one down
    futures = {executor.submit(function, task): index for index, task in enumerate(tasks)}
    results: list[Any] = [None] * len(tasks)
    pending = set(futures)
    try:
        while pending:
            done, pending = concurrent.futures.wait(
                pending, timeout=watch.poll, return_when=concurrent.futures.FIRST_COMPLETED
            )
            for future in done:
                results[futures[future]] = _result(future, futures[future], len(tasks), watch)
                if progress is not None:
                    progress(futures[future])
            if pending:
                watch.check(len(pending), len(tasks))
    except BaseException:
        for future in futures:
            future.cancel()
        raise
    return results


def _result(future: concurrent.futures.Future, index: int, count: int, watch: _ClusterWatch) -> Any:
    """The task's result; the executor's own failures (a dead process, a task Dask gave up) as one line."""
    from concurrent.futures.process import BrokenProcessPool

    try:
        from distributed import KilledWorker
    except ImportError:  # no Dask: no Dask failure to name
        KilledWorker = ()  # type: ignore[assignment,misc]
    try:
        return future.result()
    except BrokenProcessPool:
        raise ClusterError(
            f"a local worker process died (killed, or out of memory) while the study ran task {index + 1} of {count}"
        ) from None
    except KilledWorker as exc:  # the task was running on every worker that died under it
        raise ClusterError(
            f"Dask gave up task {index + 1} of {count} after the workers running it died ({' '.join(str(exc).split())})"
        ) from None
    except concurrent.futures.CancelledError:  # not by us: the cluster dropped it
        if watch.client is not None and watch.client.status != "running":
            raise ClusterError(
                f"lost the Dask scheduler at {watch.address} while task {index + 1} of {count} waited"
            ) from None
        where = f"the Dask cluster at {watch.address}" if watch.client is not None else "the executor"
        raise ClusterError(f"{where} cancelled task {index + 1} of {count}") from None


class _ClusterWatch:
    """What a Dask study watches while it waits: are there workers, which were lost, is the scheduler there."""

    def __init__(self, executor: concurrent.futures.Executor) -> None:
        self.client = getattr(executor, "_scara_pin_client", None)
        self.timeout = float(getattr(executor, "_scara_pin_timeout", CLUSTER_TIMEOUT))
        self.poll = None if self.client is None else min(1.0, self.timeout / 4)
        self.address = None if self.client is None else self.client.scheduler.address
        self.seen: set[str] = set()
        self.lost: set[str] = set()
        self.idle_since: float | None = None
        self.disconnected_since: float | None = None
        if self.client is not None:  # the workers there at the start (one lost before the first look is named)
            self.seen = self._workers()

    def _workers(self) -> set[str]:
        try:
            return set(self.client.scheduler_info(n_workers=-1)["workers"])  # type: ignore[union-attr]
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"lost the Dask scheduler at {self.address} ({exc})") from None

    def check(self, pending: int, count: int) -> None:
        """Raise ClusterError when the cluster has had no worker for the timeout, or lost its scheduler."""
        if self.client is None:
            return
        now = time.monotonic()
        if self.client.status != "running":  # reconnecting to a scheduler that went away
            if self.disconnected_since is None:
                self.disconnected_since = now
            elif now - self.disconnected_since >= self.timeout:
                raise ClusterError(
                    f"lost the Dask scheduler at {self.address} for {self.timeout:g} s: {pending} of {count} tasks "
                    "unfinished"
                )
            return
        self.disconnected_since = None
        workers = self._workers()
        self.lost |= self.seen - workers
        self.seen |= workers
        if workers:
            self.idle_since = None
            return
        if self.idle_since is None:
            self.idle_since = now
        elif now - self.idle_since >= self.timeout:
            lost = f"lost worker(s) {sorted(self.lost)}" if self.lost else "no worker seen by the study"
            raise ClusterError(
                f"the Dask cluster at {self.address} has had no worker for {self.timeout:g} s ({lost}): "
                f"{pending} of {count} tasks unfinished"
            )


def close_executor(executor: concurrent.futures.Executor, *, cancel: bool = False) -> None:
    """Shut ``executor`` down (and its Dask client, for a cluster's).

    ``cancel``: after a failure or an interrupt: cancel what waits and stop what runs at once (a
    local pool's processes are terminated) instead of waiting for it.
    """
    client = getattr(executor, "_scara_pin_client", None)
    try:
        if not cancel:
            executor.shutdown(wait=True)
        elif isinstance(executor, concurrent.futures.ProcessPoolExecutor):
            processes = list((getattr(executor, "_processes", None) or {}).values())
            executor.shutdown(wait=False, cancel_futures=True)
            for process in processes:  # our own children, by their handles
                if process.is_alive():
                    process.terminate()
            for process in processes:
                process.join(timeout=5)
        else:
            executor.shutdown(wait=False)
    finally:
        if client is not None:
            client.close(timeout=min(5.0, getattr(executor, "_scara_pin_timeout", 5.0)))
