"""The typed result of a closed-loop run, and saving it (``.npz``, CSV) with its metadata."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidArgument
from .robot import wrap_angle
from .trajectories import Reference

__all__ = ["SimulationResult", "load_result", "save_csv", "save_npz"]

FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Everything a closed-loop run produced, sampled at the control ticks.

    ``tau[k]`` is the torque held on ``[t[k], t[k+1])``; ``q[k]``, ``v[k]`` the state the
    controller measured at ``t[k]``.

    Attributes:
        robot: plant name. controller: controller name.
        joint_names: one per joint coordinate. joint_kinds: "revolute", "continuous", "prismatic".
        t: tick times [s], shape (N,).
        q: Pinocchio configurations, (N, nq). position: joint coordinates, (N, nv).
        v: joint velocities, (N, nv).
        reference: desired joint coordinates, velocities and accelerations, (N, nv) each.
        tau: applied (limited) torques, (N, nv). saturated: torque at its limit, (N, nv).
        sigma: the sliding variable for sliding-mode controllers, else None.
        effort_limit: per-joint limits [N m or N].
        control_period, plant_step: [s]. integrator: its name.
        wall_time_s: wall time of the simulation loop itself [s].
        parameters: the controller's gains. metadata: whatever reproduces the run.
    """

    robot: str
    controller: str
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    position: np.ndarray
    v: np.ndarray
    reference: Reference
    tau: np.ndarray
    saturated: np.ndarray
    sigma: np.ndarray | None
    effort_limit: np.ndarray
    control_period: float
    plant_step: float
    integrator: str
    wall_time_s: float
    parameters: dict[str, Any]
    metadata: dict[str, Any]

    @property
    def position_error(self) -> np.ndarray:
        """``actual - desired`` per tick and joint; wrapped to [-pi, pi) on continuous joints."""
        error = self.position - self.reference.q
        wrap = np.array([k == "continuous" for k in self.joint_kinds])
        if wrap.any():
            error[:, wrap] = wrap_angle(error[:, wrap])
        return error

    @property
    def velocity_error(self) -> np.ndarray:
        """``actual - desired`` joint velocity per tick."""
        return self.v - self.reference.v

    @property
    def sim_time_s(self) -> float:
        """Simulated time [s]."""
        return float(self.t[-1] - self.t[0])


def _atomic_write(path: Path, write) -> Path:
    """Write through a temporary file in the same folder, then rename: complete or absent."""
    path = Path(path)
    if not path.parent.is_dir():
        raise InvalidArgument(f"cannot write '{path}': folder '{path.parent}' does not exist")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def save_npz(result: SimulationResult, path: str | Path) -> Path:
    """Save every array of ``result`` and its metadata (as JSON) to a ``.npz`` file."""
    path = Path(path)
    if path.suffix != ".npz":
        raise InvalidArgument(f"result file must end in .npz, got '{path}'")
    header = {
        "format_version": FORMAT_VERSION,
        "robot": result.robot,
        "controller": result.controller,
        "joint_names": list(result.joint_names),
        "joint_kinds": list(result.joint_kinds),
        "control_period": result.control_period,
        "plant_step": result.plant_step,
        "integrator": result.integrator,
        "wall_time_s": result.wall_time_s,
        "parameters": result.parameters,
        "metadata": result.metadata,
    }
    arrays = {
        "t": result.t,
        "q": result.q,
        "position": result.position,
        "v": result.v,
        "reference_q": result.reference.q,
        "reference_v": result.reference.v,
        "reference_a": result.reference.a,
        "tau": result.tau,
        "saturated": result.saturated,
        "effort_limit": result.effort_limit,
        "header": np.array(json.dumps(header)),
    }
    if result.sigma is not None:
        arrays["sigma"] = result.sigma

    def write(tmp: str) -> None:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]

    return _atomic_write(path, write)


def load_result(path: str | Path) -> SimulationResult:
    """Read a result written by :func:`save_npz`.

    Raises:
        InvalidArgument: the file is missing or is not a scara_pin result.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            header = json.loads(str(archive["header"]))
            arrays = {key: archive[key] for key in archive.files if key != "header"}
    except FileNotFoundError:
        raise InvalidArgument(f"no result file '{path}'") from None
    except (OSError, ValueError, KeyError) as exc:
        raise InvalidArgument(f"'{path}' is not a scara_pin result file: {exc}") from None
    if header.get("format_version") != FORMAT_VERSION:
        raise InvalidArgument(f"'{path}' has result format {header.get('format_version')}, expected {FORMAT_VERSION}")
    return SimulationResult(
        robot=header["robot"],
        controller=header["controller"],
        joint_names=tuple(header["joint_names"]),
        joint_kinds=tuple(header["joint_kinds"]),
        t=arrays["t"],
        q=arrays["q"],
        position=arrays["position"],
        v=arrays["v"],
        reference=Reference(arrays["reference_q"], arrays["reference_v"], arrays["reference_a"]),
        tau=arrays["tau"],
        saturated=arrays["saturated"],
        sigma=arrays.get("sigma"),
        effort_limit=arrays["effort_limit"],
        control_period=header["control_period"],
        plant_step=header["plant_step"],
        integrator=header["integrator"],
        wall_time_s=header["wall_time_s"],
        parameters=header["parameters"],
        metadata=header["metadata"],
    )


def save_csv(result: SimulationResult, path: str | Path) -> Path:
    """Save the time series as CSV, one row per tick, metadata in ``#`` header lines.

    Columns: time, then per joint position, desired position, velocity, desired velocity,
    torque (and sigma for sliding-mode runs).
    """
    path = Path(path)
    columns = ["t"]
    blocks = []
    names = result.joint_names
    for label, values in (
        ("q", result.position),
        ("q_ref", result.reference.q),
        ("v", result.v),
        ("v_ref", result.reference.v),
        ("tau", result.tau),
        ("sigma", result.sigma),
    ):
        if values is None:
            continue
        columns += [f"{label}_{name}" for name in names]
        blocks.append(values)
    table = np.column_stack([result.t, *blocks])

    def write(tmp: str) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            handle.write(f"# robot={result.robot} controller={result.controller} ")
            handle.write(f"control_period={result.control_period} plant_step={result.plant_step}\n")
            handle.write(f"# parameters={json.dumps(result.parameters)}\n")
            writer = csv.writer(handle)
            writer.writerow(columns)
            writer.writerows(table.tolist())

    return _atomic_write(path, write)
