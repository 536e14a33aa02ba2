"""The speed study's figure: the tool's error and the torque's variation against the move's speed."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .figures import _figure_path, _pyplot, _save

__all__ = ["plot_speed_study"]

_STYLES = ("-", "--", ":", "-.")


def plot_speed_study(
    rows: Sequence[dict[str, Any]], path: str | Path, *, tolerance_mm: float | None = None, motor_limits=None
) -> Path:
    """Max tool error [mm] and worst joint's TV(u) against the speed scale, a line per controller and mass.

    Args:
        rows: :func:`scara_pin.studies.compare` rows over several speed scales.
        path: PNG, SVG or PDF.
        tolerance_mm: drawn as a horizontal line on the error panel.
        motor_limits: a :class:`~scara_pin.studies.speed.MotorSpeedLimits`: its two speeds drawn
            as vertical lines (the planned-torque share and the effort limit).
    """
    path = _figure_path(path)
    plt = _pyplot()
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    masses = list(dict.fromkeys(row["mass_scale"] for row in rows))
    figure, axes = plt.subplots(1, 2, figsize=(14, 4.8))
    for c, controller in enumerate(controllers):
        for m, mass in enumerate(masses):
            cells = sorted(
                (r for r in rows if r["controller"] == controller and r["mass_scale"] == mass),
                key=lambda r: r["speed_scale"],
            )
            speeds = [r["speed_scale"] for r in cells]
            style = {"color": f"C{c}", "linestyle": _STYLES[m % len(_STYLES)], "marker": "o", "markersize": 3}
            label = controller if len(masses) == 1 else f"{controller}, mass x{mass:g}"
            axes[0].plot(speeds, [r["tool_max_position_error_mm"] for r in cells], label=label, **style)
            axes[1].plot(speeds, [max(r["torque_total_variation"]) for r in cells], label=label, **style)
    if tolerance_mm is not None:
        axes[0].axhline(tolerance_mm, color="black", linewidth=0.8)
        axes[0].text(
            0.01, tolerance_mm, f"tolerance {tolerance_mm:g} mm", transform=axes[0].get_yaxis_transform(), fontsize=7
        )
    if motor_limits is not None:
        for ax in axes:
            ax.axvline(motor_limits.at_share, color="grey", linestyle="--", linewidth=0.8)
            ax.axvline(motor_limits.at_limit, color="grey", linestyle=":", linewidth=0.8)
        note = {"fontsize": 7, "va": "bottom", "ha": "right", "color": "grey", "rotation": 90}
        place = axes[0].get_xaxis_transform()  # x in data, y in axes fraction
        axes[0].text(motor_limits.at_share, 0.02, "planned within the margins", transform=place, **note)
        axes[0].text(motor_limits.at_limit, 0.02, "motors at their limits", transform=place, **note)
    labels = ("max tool position error [mm]", "TV(u) of the worst joint [N m or N]")
    for ax, label in zip(axes, labels, strict=True):
        ax.set_xlabel("speed scale of the move (1 = as planned)")
        ax.set_ylabel(label)
        ax.set_yscale("log")
        ax.grid(True, which="both", linewidth=0.3)
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    first = rows[0]
    duration = first.get("reference_duration")
    planned = "" if duration is None else f", move {duration * first['speed_scale']:.3g} s at x1"
    figure.suptitle(
        f"speed study: {first['robot']}, plant {first['plant']}, control period {first['control_period'] * 1e3:g} ms"
        + planned
    )
    figure.tight_layout()
    return _save(figure, path)
