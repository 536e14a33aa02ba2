"""The paper's Figures 6-11 for any run: positions, velocities, errors, sigma, torques."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InvalidArgument, MissingDependency
from ..files import atomic_write
from ..results import SimulationResult

__all__ = ["FIGURE_FORMATS", "plot_comparison", "plot_distributions", "plot_result", "result_figure"]

FIGURE_FORMATS = (".png", ".svg", ".pdf")


def plot_result(result: SimulationResult, path: str | Path, *, switching_gain=None, boundary_layer=None) -> Path:
    """Save :func:`result_figure` of ``result``; the format follows the extension (PNG, SVG, PDF).

    Raises:
        InvalidArgument: the extension is not one of :data:`FIGURE_FORMATS`.
    """
    path = _figure_path(path)
    figure = result_figure(result, switching_gain=switching_gain, boundary_layer=boundary_layer)
    return _save(figure, path)


def result_figure(result: SimulationResult, *, switching_gain=None, boundary_layer=None):
    """The paper's Figures 6-11 for ``result`` as one matplotlib figure (Agg backend).

    Rows: joint positions (desired dotted, actual solid), velocities, position errors,
    velocity errors, the sliding variable sigma with its +-eps band (sliding-mode runs), and
    torques with +-u0 (sliding-mode runs) and the effort limits. One column per joint.

    Args:
        result: the run.
        switching_gain: u0 per joint for the torque band (default: the run's parameters).
        boundary_layer: eps per joint for the sigma band (default: the run's parameters).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingDependency("matplotlib is not installed; pip install 'scara_pin[plot]'") from None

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

    n = len(result.joint_names)
    figure, axes = plt.subplots(len(rows), n, figsize=(4.2 * n, 2.1 * len(rows)), sharex=True, squeeze=False)
    for r, (label, series, unit) in enumerate(rows):
        for i in range(n):
            ax = axes[r][i]
            actual, desired = series(i)
            ax.plot(result.t, actual, color="C0", linewidth=1.0, label="actual")
            if desired is not None:
                ax.plot(result.t, desired, color="k", linestyle=":", linewidth=1.4, label="desired")
            if label == "sigma" and eps.size == n:
                ax.axhline(eps[i], color="C3", linestyle="--", linewidth=0.8, label="+-eps")
                ax.axhline(-eps[i], color="C3", linestyle="--", linewidth=0.8)
            if label == "torque":
                if u0.size == n:
                    ax.axhline(u0[i], color="C2", linestyle="--", linewidth=0.8, label="+-u0")
                    ax.axhline(-u0[i], color="C2", linestyle="--", linewidth=0.8)
                limit = result.effort_limit[i]
                peak = max(np.abs(result.tau[:, i]).max(), u0[i] if u0.size == n else 0.0, 1e-9)
                if limit <= 3.0 * peak:
                    ax.axhline(limit, color="C3", linewidth=0.8, label="effort limit")
                    ax.axhline(-limit, color="C3", linewidth=0.8)
                    ax.set_ylim(-1.1 * limit, 1.1 * limit)
                else:  # the limit would squash the torque to a line: state it instead
                    ax.set_ylim(-1.15 * peak, 1.15 * peak)
                    ax.text(
                        0.99,
                        0.03,
                        f"effort limit +-{limit:g} {effort_units[i]} (off scale)",
                        transform=ax.transAxes,
                        ha="right",
                        va="bottom",
                        fontsize=7,
                        color="C3",
                    )
                ax.set_xlabel("time [s]")
            if r == 0:
                ax.set_title(result.joint_names[i])
            ax.set_ylabel(f"{label} {unit(i)}")
            ax.grid(True, linewidth=0.3)
            if (i == n - 1 and r in (0, len(rows) - 1)) or (label == "sigma" and i == n - 1):
                ax.legend(fontsize=7, loc="best")
    figure.suptitle(
        f"{result.robot}, controller {result.controller}, control period {result.control_period * 1e3:g} ms",
        fontsize=10,
    )
    figure.tight_layout()
    return figure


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
    """Controllers side by side: worst joint's max position error and torque variation per plant mass.

    Args:
        rows: :func:`scara_pin.studies.compare` rows.
        path: PNG, SVG or PDF.
    """
    path = _figure_path(path)
    plt = _pyplot()
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    masses = list(dict.fromkeys(row["mass_scale"] for row in rows))
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    width = 0.8 / max(len(masses), 1)
    for m, mass in enumerate(masses):
        cells = {row["controller"]: row for row in rows if row["mass_scale"] == mass}
        x = np.arange(len(controllers)) + (m - (len(masses) - 1) / 2) * width
        for ax, key in zip(axes, ("max_abs_position_error", "torque_total_variation"), strict=True):
            values = [max(cells[c][key]) if c in cells else np.nan for c in controllers]
            ax.bar(x, values, width, label=f"plant mass x{mass:g}", color=f"C{m}")
    for ax, label in zip(axes, ("max |e| over joints [rad or m]", "TV(u) of the worst joint [N m or N]"), strict=True):
        ax.set_xticks(np.arange(len(controllers)), controllers)
        ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", linewidth=0.3)
    axes[0].legend(fontsize=8)
    first = rows[0]
    figure.suptitle(f"{first['robot']}, plant {first['plant']}, control period {first['control_period'] * 1e3:g} ms")
    figure.tight_layout()

    return _save(figure, path)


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
