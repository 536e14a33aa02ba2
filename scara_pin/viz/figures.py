"""The paper's Figures 6-11 for any run (positions, velocities, errors, sigma, torques), the tool's error, studies."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InvalidArgument, MissingDependency
from ..files import atomic_write
from ..results import SimulationResult, ToolPath
from ..robot import Robot

__all__ = [
    "FIGURE_FORMATS",
    "comparison_figure",
    "plant_label",
    "plot_comparison",
    "plot_distributions",
    "plot_result",
    "result_figure",
    "switching_band_center",
]

FIGURE_FORMATS = (".png", ".svg", ".pdf")


def plot_result(
    result: SimulationResult, path: str | Path, *, robot: Robot | None = None, switching_gain=None, boundary_layer=None
) -> Path:
    """Save :func:`result_figure` of ``result``; the format follows the extension (PNG, SVG, PDF).

    Raises:
        InvalidArgument: the extension is not one of :data:`FIGURE_FORMATS`.
    """
    path = _figure_path(path)
    figure = result_figure(result, robot=robot, switching_gain=switching_gain, boundary_layer=boundary_layer)
    return _save(figure, path)


def switching_band_center(result: SimulationResult, robot: Robot | None = None) -> np.ndarray | None:
    """The sliding-mode torque's non-switching part per tick (N, nv), around which ``+-u0`` lies.

    Every sliding-mode law here commands ``tau = model term - u0 sat(...)``, so the switched part
    stays within ``+-u0`` of the model term. For the explicit laws (``vs``, ``vs-eq``) the
    switched part is ``-u0 sat(sigma / eps)`` of the logged sigma, so the model term is ``tau``
    minus it: ``G(q)`` (with gravity compensation) or the equivalent control, exactly as the law
    computed it. For ``vs-implicit`` the switched part comes from the predicted sigma, which is not
    logged; its model term is ``G(q)``, computed here on ``robot`` at the logged ``q`` (the law
    used the measured ``q``). Ticks where the torque sat at the effort limit are NaN (the
    difference there is not the model term). None: not a sliding-mode run, or ``vs-implicit``
    with gravity compensation and no ``robot``.
    """
    params = result.parameters
    if "switching_gain" not in params or result.sigma is None:
        return None
    u0 = np.asarray(params["switching_gain"], dtype=float) * np.ones(len(result.joint_names))
    if result.controller == "vs-implicit":
        if not params.get("gravity_compensation", False):
            return np.zeros_like(result.tau)
        if robot is None:
            return None
        return np.array([robot.gravity(q) for q in result.q])
    eps = np.asarray(params.get("boundary_layer", 0.0), dtype=float) * np.ones(len(result.joint_names))
    layer = np.clip(result.sigma / np.where(eps > 0, eps, 1.0), -1.0, 1.0)
    switch = np.where(eps > 0, layer, np.sign(result.sigma))  # eps = 0: the ideal relay
    center = result.tau + u0 * switch
    center[result.saturated] = np.nan
    return center


def plant_label(result: SimulationResult) -> str:
    """The plant in a few words, from the run's metadata: ``plant realistic, masses x1.43``."""
    scenario_plant = result.metadata.get("scenario", {}).get("plant") or {}
    label = f"plant {scenario_plant.get('preset', 'ideal')}"
    mass = (result.metadata.get("plant") or {}).get("mass_scale", 1.0)
    if isinstance(mass, (int, float)) and mass != 1.0:
        label += f", masses x{mass:.3g}"
    if set(scenario_plant) - {"preset", "mass_scale"}:
        label += " (changed)"
    return label


def result_figure(result: SimulationResult, *, robot: Robot | None = None, switching_gain=None, boundary_layer=None):
    """The paper's Figures 6-11 for ``result`` as one matplotlib figure (Agg backend), and the tool's error.

    Rows: joint positions (desired dotted, actual solid), velocities, position errors,
    velocity errors, the sliding variable sigma with its +-eps band (sliding-mode runs), and
    torques with the +-u0 band around the law's model term (:func:`switching_band_center`) and
    the effort limits; one column per joint. Last row, in task space: the tool frame's position
    error (per world axis and its length) [mm] and orientation error [mrad], where the result
    carries a tool path or ``robot`` is given to compute one.

    Args:
        result: the run.
        robot: the run's arm, for the tool path (when the result has none) and for the gravity
            the ``vs-implicit`` band is drawn around.
        switching_gain: u0 per joint for the torque band (default: the run's parameters).
        boundary_layer: eps per joint for the sigma band (default: the run's parameters).
    """
    plt = _pyplot()
    params = result.parameters
    u0 = np.asarray(switching_gain if switching_gain is not None else params.get("switching_gain", []), float)
    eps = np.asarray(boundary_layer if boundary_layer is not None else params.get("boundary_layer", []), float)
    units = ["m" if kind == "prismatic" else "rad" for kind in result.joint_kinds]
    effort_units = ["N" if kind == "prismatic" else "N m" for kind in result.joint_kinds]
    rows = [
        ("position", lambda i: (result.position[:, i], result.reference.q[:, i]), lambda i: f"[{units[i]}]"),
        ("velocity", lambda i: (result.v[:, i], result.reference.v[:, i]), lambda i: f"[{units[i]}/s]"),
        ("position error", lambda i: (result.position_error[:, i], None), lambda i: f"[{units[i]}]"),
        ("velocity error", lambda i: (result.velocity_error[:, i], None), lambda i: f"[{units[i]}/s]"),
    ]
    sigma = result.sigma
    if sigma is not None:
        rows.append(("sigma", lambda i: (sigma[:, i], None), lambda i: "[-]"))
    rows.append(("torque", lambda i: (result.tau[:, i], None), lambda i: f"[{effort_units[i]}]"))
    tool = result.tool
    if tool is None and robot is not None:
        from ..metrics import tool_path

        tool = tool_path(result, robot, result.metadata.get("scenario", {}).get("tool_frame"))
    n = len(result.joint_names)
    center = switching_band_center(result, robot) if u0.size == n else None

    tool_height = 1.3 if tool is not None else 0.0
    figure = plt.figure(figsize=(max(4.2 * n, 8.4), 2.1 * (len(rows) + tool_height)), layout="constrained")
    if tool is not None:  # two grids, so the task-space row's titles do not space out the joint rows
        outer = figure.add_gridspec(2, 1, height_ratios=[len(rows), tool_height])
        grid, tool_grid = outer[0].subgridspec(len(rows), n), outer[1].subgridspec(1, 2)
    else:
        grid, tool_grid = figure.add_gridspec(len(rows), n), None
    axes = [[figure.add_subplot(grid[r, i]) for i in range(n)] for r in range(len(rows))]
    first = axes[0][0]
    for r, (label, series, unit) in enumerate(rows):
        for i in range(n):
            ax = axes[r][i]
            if ax is not first:
                ax.sharex(first)
            actual, desired = series(i)
            ax.plot(result.t, actual, color="C0", linewidth=1.0, label="actual")
            if desired is not None:
                ax.plot(result.t, desired, color="k", linestyle=":", linewidth=1.4, label="desired")
            if label == "sigma" and eps.size == n:
                ax.axhline(eps[i], color="C3", linestyle="--", linewidth=0.8, label="+-eps")
                ax.axhline(-eps[i], color="C3", linestyle="--", linewidth=0.8)
            if label == "torque":
                _torque_panel(ax, result, i, u0, center, effort_units[i])
            if r < len(rows) - 1:
                ax.tick_params(labelbottom=False)
            if r == 0:
                ax.set_title(result.joint_names[i])
            ax.set_ylabel(f"{label} {unit(i)}")
            ax.grid(True, linewidth=0.3)
            if (i == n - 1 and r in (0, len(rows) - 1)) or (label == "sigma" and i == n - 1):
                ax.legend(fontsize=7, loc="best")
    if tool is not None and tool_grid is not None:
        _tool_panels(figure, tool_grid, result, tool, first)
    figure.suptitle(
        f"{result.robot}, controller {result.controller}, {plant_label(result)}, "
        f"control period {result.control_period * 1e3:g} ms",
        fontsize=10,
    )
    return figure


def _torque_panel(ax, result: SimulationResult, i: int, u0: np.ndarray, center: np.ndarray | None, unit: str) -> None:
    """Torque of joint ``i`` with the +-u0 band around the law's model term and the effort limit."""
    n = len(result.joint_names)
    if u0.size == n:
        if center is not None:
            ax.fill_between(
                result.t,
                center[:, i] - u0[i],
                center[:, i] + u0[i],
                color="C2",
                alpha=0.18,
                linewidth=0,
                label="model term +- u0",
            )
            ax.plot(result.t, center[:, i], color="C2", linewidth=0.8, linestyle="--", label="model term")
        else:  # vs-implicit with gravity compensation and no model to compute G(q) with
            ax.text(0.01, 0.97, "+-u0 band: needs the model", transform=ax.transAxes, fontsize=7, va="top")
    limit = result.effort_limit[i]
    reach = np.abs(result.tau[:, i]).max()
    if center is not None and u0.size == n:
        reach = max(reach, float(np.nanmax(np.abs(center[:, i]), initial=0.0)) + u0[i])
    peak = max(reach, 1e-9)
    if limit <= 3.0 * peak:
        ax.axhline(limit, color="C3", linewidth=0.8, label="effort limit")
        ax.axhline(-limit, color="C3", linewidth=0.8)
        ax.set_ylim(-1.1 * limit, 1.1 * limit)
    else:  # the limit would squash the torque to a line: state it instead
        ax.set_ylim(-1.15 * peak, 1.15 * peak)
        ax.text(
            0.99,
            0.03,
            f"effort limit +-{limit:g} {unit} (off scale)",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            color="C3",
        )
    ax.set_xlabel("time [s]")


def _tool_panels(figure, grid, result: SimulationResult, tool: ToolPath, first) -> None:
    """The task-space row: the tool's position error [mm] and orientation error [mrad] against time."""
    position_ax = figure.add_subplot(grid[0, 0])
    angle_ax = figure.add_subplot(grid[0, 1])
    error_mm = 1e3 * tool.position_error
    for axis, name in enumerate("xyz"):
        position_ax.plot(result.t, error_mm[:, axis], linewidth=0.8, color=f"C{axis + 1}", label=f"{name} (world)")
    position_ax.plot(result.t, 1e3 * tool.position_error_norm, color="k", linewidth=1.2, label="|e|")
    position_ax.set_ylabel("tool position error [mm]")
    position_ax.set_title(f"tool frame {tool.frame}: position (actual - desired)", fontsize=9)
    position_ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    angle_ax.plot(result.t, 1e3 * tool.orientation_error, color="C0", linewidth=1.0)
    angle_ax.set_ylabel("tool orientation error [mrad]")
    angle_ax.set_title("orientation: angle of R_desired^T R_actual", fontsize=9)
    for ax in (position_ax, angle_ax):
        ax.sharex(first)
        ax.set_xlabel("time [s]")
        ax.grid(True, linewidth=0.3)


def _figure_path(path: str | Path) -> Path:
    path = Path(path)
    if path.suffix.lower() not in FIGURE_FORMATS:
        raise InvalidArgument(f"figure must end in {', '.join(FIGURE_FORMATS)}, got '{path}'")
    return path


def _save(figure, path: Path) -> Path:
    """Write ``figure`` completely or not at all, in the format of the extension, and close it."""
    import matplotlib.pyplot as plt

    def write(tmp: str) -> None:
        figure.savefig(tmp, format=path.suffix.lower()[1:], dpi=110)

    try:
        return atomic_write(path, write)
    finally:
        plt.close(figure)


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingDependency("matplotlib is not installed; pip install 'scara_pin[plot]'") from None
    return plt


def plot_comparison(rows, path: str | Path) -> Path:
    """Save :func:`comparison_figure` of ``rows`` as PNG, SVG or PDF (by the extension of ``path``)."""
    path = _figure_path(path)
    return _save(comparison_figure(rows), path)


def comparison_figure(rows):
    """Controllers side by side per plant mass: worst joint's max error, the tool's max error, TV(u).

    Args:
        rows: :func:`scara_pin.studies.compare` rows (the tool panel needs their ``tool_*`` keys).
    """
    plt = _pyplot()
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    masses = list(dict.fromkeys(row["mass_scale"] for row in rows))
    panels = [
        ("max_abs_position_error", "max |e| over joints [rad or m]"),
        ("torque_total_variation", "TV(u) of the worst joint [N m or N]"),
    ]
    if all("tool_max_position_error_mm" in row for row in rows):
        panels.insert(1, ("tool_max_position_error_mm", f"tool {rows[0]['tool_frame']}: max position error [mm]"))
    figure, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.4), layout="constrained")
    width = 0.8 / max(len(masses), 1)
    for m, mass in enumerate(masses):
        cells = {row["controller"]: row for row in rows if row["mass_scale"] == mass}
        x = np.arange(len(controllers)) + (m - (len(masses) - 1) / 2) * width
        for ax, (key, _) in zip(axes, panels, strict=True):
            values = [float(np.max(cells[c][key])) if c in cells else np.nan for c in controllers]
            ax.bar(x, values, width, label=f"plant mass x{mass:g}", color=f"C{m}")
    for ax, (_, label) in zip(axes, panels, strict=True):
        # Names like vs-implicit are wider than a group of bars: slanted, they do not run together.
        ax.set_xticks(np.arange(len(controllers)), controllers, rotation=35, ha="right", rotation_mode="anchor")
        ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", linewidth=0.3)
    axes[0].legend(fontsize=8)
    first = rows[0]
    figure.suptitle(f"{first['robot']}, plant {first['plant']}, control period {first['control_period'] * 1e3:g} ms")
    return figure


def plot_distributions(rows, path: str | Path) -> Path:
    """Monte Carlo distributions: per controller, max position error and TV(u) of the worst joint (boxes).

    Args:
        rows: :func:`scara_pin.studies.montecarlo.montecarlo` rows.
        path: PNG, SVG or PDF.
    """
    path = _figure_path(path)
    plt = _pyplot()
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, label in (
        (axes[0], "max_abs_position_error", "max |e|, worst joint [rad or m]"),
        (axes[1], "torque_total_variation", "TV(u), worst joint [N m or N]"),
    ):
        data = [[max(row[key]) for row in rows if row["controller"] == c] for c in controllers]
        ax.boxplot(data, whis=(5, 95))
        ax.set_xticks(np.arange(1, len(controllers) + 1), controllers)
        ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", linewidth=0.3)
    runs = len({row["run"] for row in rows})
    figure.suptitle(f"{rows[0]['robot']}: {runs} random plants (boxes: quartiles, whiskers 5-95 %)")
    figure.tight_layout()

    return _save(figure, path)
