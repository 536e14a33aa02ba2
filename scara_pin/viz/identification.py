"""The identification figure: held-out torque prediction, the base parameters with their spread, the excitation.

One row per joint: the excitation's joint position over one period with the position limits
(left), and on the held-out move the measured torque against the nominal model's prediction
(middle) and the identified model's (right), each titled with its RMS error as a share of the
RMS torque (the validation's figure: only the samples where the joint moves count; the others
are shaded). On the far right, over all rows: each base parameter's magnitude on a log scale
with its least-squares standard deviation as an error bar, the physically consistent value and
the nominal model's, and the relative standard deviation ``std / |value|`` beside it.

Parameter names are shortened: the joint becomes its number (``Izz[joint1]`` -> ``Izz1``),
``armature``, ``viscous``, ``coulomb`` and ``offset`` become ``Ia``, ``fv``, ``fc`` and ``off``,
and a combination of more than three terms shows its first three and how many more it has.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InvalidArgument
from ..identification.estimate import IdentificationData
from ..identification.regressor import BaseParameters, parameter_vector, prismatic_mask
from ..identification.workflow import IdentificationResult
from ..robot import Robot
from .figures import _figure_path, _pyplot, _save

__all__ = ["build_identification_figure", "identification_figure", "parameter_labels"]

_SHORT_KINDS = {"armature": "Ia", "viscous": "fv", "coulomb": "fc", "offset": "off"}

# The time series' legend entries, in this order (a label contains one of these).
_SERIES_ORDER = ("excitation", "position limit", "at rest", "measured", "nominal", "identified")

# The position limits are drawn where the axis that includes them is at most this many times the move's span.
_LIMIT_ZOOM = 5.0

# A relative standard deviation above this reads as "not well identified" (drawn in red).
_LOOSE = 0.1


def parameter_labels(base: BaseParameters, joint_names, *, terms: int = 3) -> tuple[str, ...]:
    """Short names of the base parameters: ``"Izz1 + 0.0625 m2 + Ia1"``, ``"Ixx2 + Izz1 + 0.0185 m2 ... (+9)"``.

    Args:
        base: the base parameters.
        joint_names: the joints, in order (their number replaces their name).
        terms: the most terms of a combination written out.
    """
    number = {name: str(i + 1) for i, name in enumerate(joint_names)}

    def short(name: str) -> str:
        kind, _, joint = name.rstrip("]").partition("[")
        return _SHORT_KINDS.get(kind, kind) + number.get(joint, joint)

    labels = []
    for row, lead in enumerate(base.independent):
        parts = [short(base.names[lead])]
        for column, index in enumerate(base.dependent):
            weight = float(base.combination[row, column])
            if weight != 0.0:
                factor = "" if abs(abs(weight) - 1.0) < 1e-4 else f"{abs(weight):.3g} "
                parts.append(f"{'-' if weight < 0 else '+'} {factor}{short(base.names[index])}")
        label = " ".join(parts[:terms])
        if len(parts) > terms:
            label += f" ... (+{len(parts) - terms})"
        labels.append(label)
    return tuple(labels)


def _checked(
    result: IdentificationResult, nominal_robot: Robot | None
) -> tuple[IdentificationData, np.ndarray, np.ndarray]:
    """The held-out log and both predictions; refuses, before drawing, a result without them or another arm."""
    held_out, nominal, identified = result.held_out, result.held_out_nominal, result.held_out_identified
    if held_out is None or nominal is None or identified is None:
        raise InvalidArgument(
            "the identification result has no held-out move to draw; estimate with validation_log=... "
            "(identify() always records one)"
        )
    joints = tuple(result.model.joint_names)
    if nominal_robot is not None and tuple(nominal_robot.joint_names) != joints:
        raise InvalidArgument(
            f"nominal_robot has joints {list(nominal_robot.joint_names)}; the result is of {list(joints)}"
        )
    return held_out, nominal, identified


def identification_figure(
    result: IdentificationResult, path: str | Path, *, nominal_robot: Robot | None = None
) -> Path:
    """Save :func:`build_identification_figure` of ``result`` as PNG, SVG or PDF (by the extension of ``path``).

    The file is written completely or not at all.

    Args:
        result: what :func:`~scara_pin.identification.identify` (or
            :func:`~scara_pin.identification.estimate_model` with a ``validation_log``) returned.
        path: the figure's file.
        nominal_robot: the nominal model the result was identified from: the position limits and
            units of the excitation panel, and the nominal values on the parameter panel.

    Raises:
        InvalidArgument: the extension is not PNG, SVG or PDF, the folder is missing, the result
            has no held-out move, or ``nominal_robot`` has other joints.
        MissingDependency: matplotlib is not installed.
    """
    path = _figure_path(path)
    _checked(result, nominal_robot)
    return _save(build_identification_figure(result, nominal_robot=nominal_robot), path)


def build_identification_figure(result: IdentificationResult, *, nominal_robot: Robot | None = None):
    """The identification figure as a matplotlib figure (Agg backend); see the module docstring.

    Axes: three per joint (excitation, nominal, identified), then the parameter magnitudes and
    their relative standard deviations: ``3 nv + 2``.

    Raises:
        InvalidArgument: see :func:`identification_figure`.
        MissingDependency: matplotlib is not installed.
    """
    held_out, nominal_torque, identified_torque = _checked(result, nominal_robot)
    plt = _pyplot()
    joints = tuple(result.model.joint_names)
    nv = len(joints)
    if nominal_robot is None:
        position_unit, effort_unit = ["rad or m"] * nv, ["N m or N"] * nv
    else:
        prismatic = prismatic_mask(nominal_robot)
        position_unit = ["m" if p else "rad" for p in prismatic]
        effort_unit = ["N" if p else "N m" for p in prismatic]
    labels = parameter_labels(result.base, joints)
    height = max(2.1 * nv + 2.4, 0.19 * len(labels) + 2.8)
    figure = plt.figure(figsize=(19, height), layout="constrained")
    grid = figure.add_gridspec(nv, 5, width_ratios=[1.0, 1.35, 1.35, 1.25, 0.5])

    excitation_times, excitation_positions, excitation_title = _excitation(result)
    validation = result.validation
    rows = held_out.rows
    for j, joint in enumerate(joints):
        ax = figure.add_subplot(grid[j, 0])
        ax.plot(excitation_times, excitation_positions[:, j], color="C2", linewidth=1.2, label="excitation")
        limits = (
            (-np.inf, np.inf)
            if nominal_robot is None
            else (nominal_robot.position_lower[j], nominal_robot.position_upper[j])
        )
        note = _draw_limits(ax, excitation_positions[:, j], limits, position_unit[j])
        ax.set_ylabel(f"q [{position_unit[j]}]")
        name = f"{joint} ({note})" if note else joint
        ax.set_title(f"{excitation_title}\n{name}" if j == 0 else name, fontsize=9, loc="left")
        if j == nv - 1:
            ax.set_xlabel("time [s]")
        shared = None
        for column, (predicted, model, color) in enumerate(
            ((nominal_torque, "nominal", "C3"), (identified_torque, "identified", "C0")), start=1
        ):
            ax = figure.add_subplot(grid[j, column], sharey=shared)
            shared = ax
            ax.fill_between(
                held_out.t,
                0,
                1,
                where=~rows[:, j],
                transform=ax.get_xaxis_transform(),
                color="0.9",
                linewidth=0,
                label="joint at rest (not counted in the error)",
            )
            ax.plot(held_out.t, held_out.torque[:, j], color="0.35", linewidth=2.2, label="measured torque")
            # At rest the model's Coulomb term follows the sign of a velocity that is only noise: drawn faint.
            ax.plot(held_out.t, predicted[:, j], color=color, linewidth=0.6, alpha=0.3)
            moving = np.where(rows[:, j], predicted[:, j], np.nan)
            ax.plot(held_out.t, moving, color=color, linewidth=0.9, label=f"{model} model's torque")
            error = None if validation is None else getattr(validation, model)[j]
            text = "" if error is None or not np.isfinite(error) else f": error {100 * error:.3g} %"
            header = f"held-out move, {model} model (RMS error, % of RMS torque)\n" if j == 0 else ""
            ax.set_title(f"{header}{joint}{text}", fontsize=9, loc="left")
            ax.set_ylabel(f"torque [{effort_unit[j]}]")
            if j == nv - 1:
                ax.set_xlabel("time [s]")

    _parameter_panels(figure, grid, result, labels, nominal_robot)
    _legend(figure)
    excitation = result.excitation
    condition = (
        ""
        if excitation is None
        else f"; excitation condition number {excitation.condition_before:.3g} -> {excitation.condition_after:.3g}"
    )
    figure.suptitle(
        f"Identification of {result.model.robot}: {nv} joints, {result.base.size} base parameters{condition}; "
        f"filter: {result.data.filter.describe()}",
        fontsize=10,
    )
    return figure


def _draw_limits(ax, position: np.ndarray, limits: tuple[float, float], unit: str) -> str:
    """Draw the position limits as dashed lines if the move keeps a fifth of the axis; else say them in words.

    Returns the limits not drawn, in words (empty if none).
    """
    finite = [float(limit) for limit in limits if np.isfinite(limit)]
    if not finite:
        return ""
    low, high = float(position.min()), float(position.max())
    if max(high, *finite) - min(low, *finite) <= _LIMIT_ZOOM * max(high - low, 1e-9):
        for limit in finite:
            ax.axhline(limit, color="C3", linestyle="--", linewidth=0.9, label="position limit")
        return ""
    if len(finite) == 2 and abs(finite[0] + finite[1]) < 1e-9 * abs(finite[1]):
        return f"limits ±{finite[1]:.3g} {unit}, off scale"
    return f"limit{'s' if len(finite) == 2 else ''} {', '.join(f'{limit:.3g}' for limit in finite)} {unit}, off scale"


def _legend(figure) -> None:
    """One legend below the axes: the time series' entries on its first row, the parameters' on its second."""
    rows: list[dict[str, object]] = [{}, {}]
    for ax in figure.axes:
        parameters = ax.get_xscale() == "log"
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            rows[parameters].setdefault(label, handle)
    series, parameters = (list(row.items()) for row in rows)
    series.sort(key=lambda entry: [key in entry[0] for key in _SERIES_ORDER].index(True))
    parameters.sort(key=lambda entry: "least squares" not in entry[0])  # the estimate first, then the others
    # Matplotlib fills a legend column by column, the first columns taking the extra entries.
    entries = []
    for column, entry in enumerate(series):
        entries.append(entry)
        if column < len(parameters):
            entries.append(parameters[column])
    entries += parameters[len(series) :]
    labels, handles = zip(*entries, strict=True)
    figure.legend(handles, labels, loc="outside lower center", ncols=len(series), fontsize=8, frameon=False)


def _excitation(result: IdentificationResult) -> tuple[np.ndarray, np.ndarray, str]:
    """The excitation's positions over one period (the designed move), else the recorded move (filtered)."""
    if result.excitation is not None:
        trajectory = result.excitation.trajectory
        period = 1.0 / trajectory.base_frequency
        times = np.linspace(0.0, period, 400)
        return times, trajectory.sample_many(times).q, f"excitation over one period ({period:.3g} s)"
    return result.data.t, result.data.position, "excitation as recorded (filtered)"


def _parameter_panels(figure, grid, result: IdentificationResult, labels, nominal_robot: Robot | None) -> None:
    """Magnitudes on a log scale with ± std, and std / |value|, one row per base parameter."""
    fit = result.weighted if result.weighted is not None else result.ordinary
    kind = "weighted" if result.weighted is not None else "ordinary"
    rows = np.arange(len(labels))
    magnitude = np.abs(fit.values)
    consistent = np.abs(result.base_values)
    nominal = None if nominal_robot is None else np.abs(result.base.from_full(parameter_vector(nominal_robot)))
    shown = np.concatenate([magnitude, consistent, [] if nominal is None else nominal])
    shown = shown[shown > 0]
    floor = max(float(shown.min()) / 3.0, float(shown.max()) * 1e-8) if shown.size else 1e-6
    ceiling = float(shown.max()) * 3.0 if shown.size else 1.0

    ax = figure.add_subplot(grid[:, 3])
    ax.set_xscale("log")
    # On a log axis a bar reaching below zero is clipped at the left edge: "not told apart from zero".
    lower = np.minimum(fit.std, magnitude - floor)
    positive = fit.values >= 0
    for mask, face, name in ((positive, "C0", "> 0"), (~positive, "white", "< 0")):
        ax.errorbar(
            magnitude[mask],
            rows[mask],
            xerr=[np.maximum(lower[mask], 0.0), fit.std[mask]],
            fmt="o",
            color="C0",
            markerfacecolor=face,
            markersize=4.5,
            elinewidth=1.2,
            capsize=2,
            label=f"{kind} least squares ± std (value {name})",
        )
    ax.plot(consistent, rows, "d", color="C1", markersize=3.5, zorder=4, label="physically consistent (the model's)")
    if nominal is not None:
        ax.plot(nominal, rows, "x", color="0.4", markersize=4.5, zorder=4, label="nominal model's parameter (0: none)")
    ax.set_xlim(floor, ceiling)
    ax.set_yticks(rows, labels, fontsize=7)
    ax.set_ylim(len(labels) - 0.5, -0.5)
    ax.grid(axis="x", which="major", color="0.9")
    ax.set_xlabel("|base parameter| [SI units of each]\nnames: the joint's number; Ia armature, fv fc off friction")
    ax.set_title("base parameters", fontsize=9, loc="left")

    spread = figure.add_subplot(grid[:, 4], sharey=ax)
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.where(magnitude > 0, fit.std / magnitude, np.inf)
    shown_relative = np.clip(relative, 1e-9, 1e3)  # a parameter of value 0 (inf) reaches the right edge
    edge = max(float(shown_relative.min()) / 3.0, 1e-9)
    spread.set_xscale("log")
    colors = np.where(relative > _LOOSE, "C3", "C0")
    spread.barh(rows, shown_relative - edge, left=edge, color=colors, height=0.6)
    spread.axvline(_LOOSE, color="C3", linestyle=":", linewidth=0.9)
    spread.set_xlim(edge, max(float(shown_relative.max()) * 3.0, 1.0))
    spread.tick_params(axis="y", labelleft=False)
    spread.grid(axis="x", which="major", color="0.9")
    spread.set_xlabel(f"std / |value|\n(red: > {_LOOSE:.0%})")
    spread.set_title("relative std", fontsize=9, loc="left")
