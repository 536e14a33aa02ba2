"""The identification figure and the search's progress display."""

from __future__ import annotations

import io
import re
import sys

import numpy as np
import pinocchio as pin
import pytest

from scara_pin.errors import InvalidArgument, MissingDependency
from scara_pin.identification import BaseParameters, FourierExcitation, apply_model, identify, prediction_error
from scara_pin.viz import SearchProgress, build_identification_figure, identification_figure, parameter_labels

matplotlib = pytest.importorskip("matplotlib")
pytest.importorskip("cvxpy")  # the consistent estimate: a physical model, so apply_model can check the prediction

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result(scara):
    """A short identification of a SCARA heavier than its URDF, with armature (4 s moves)."""
    plant = scara.with_payload(1.5, (0.02, -0.01, 0.03), (0.002, 0.003, 0.004)).with_armature(np.array([0.07, 0.045]))
    return identify(scara, plant, design_options={"base_frequency": 0.25, "max_evaluations": 150, "seed": 4})


def rnea_with_friction(robot, data) -> np.ndarray:
    """Torque at the data's states by Pinocchio's RNEA (armature included) plus the friction the model believes in.

    Its Coulomb part acts along the data's filtered direction: the held-out torque it is compared
    with went through the same filter.
    """
    model, pin_data = robot.model, robot.model.createData()
    torque = np.array(
        [
            pin.rnea(model, pin_data, robot.configuration(q), v, a)
            for q, v, a in zip(data.position, data.velocity, data.acceleration, strict=True)
        ]
    )
    friction = robot.friction
    assert data.direction is not None
    return torque + friction.viscous * data.velocity + friction.coulomb * data.direction + friction.offset


# ------------------------------------------------------------------------ the result's held-out fields
def test_held_out_predictions_are_each_models_inverse_dynamics(scara, result):
    """The stored predictions against RNEA on the URDF and on the identified model applied to the arm."""
    held_out = result.held_out
    np.testing.assert_allclose(result.held_out_nominal, rnea_with_friction(scara, held_out), rtol=1e-9, atol=1e-9)
    identified = apply_model(scara, result.model)
    expected = rnea_with_friction(identified, held_out)
    np.testing.assert_allclose(result.held_out_identified, expected, rtol=1e-7, atol=1e-7)
    # The validation's errors are of these predictions.
    np.testing.assert_allclose(
        result.validation.identified, prediction_error(held_out.torque, expected, held_out.rows), rtol=1e-6
    )


# ------------------------------------------------------------------------------------------ the figure
def test_figure_has_three_axes_per_joint_and_two_for_the_parameters(scara, result):
    figure = build_identification_figure(result, nominal_robot=scara)
    try:
        nv = scara.nv
        assert len(figure.axes) == 3 * nv + 2
        held_out = result.held_out
        for j in range(nv):
            excitation, nominal, identified = figure.axes[3 * j : 3 * j + 3]
            # The excitation over one period.
            trajectory = result.excitation.trajectory
            line = excitation.get_lines()[0]
            t = line.get_xdata()
            assert t[0] == 0.0 and t[-1] == pytest.approx(1.0 / trajectory.base_frequency)
            np.testing.assert_allclose(line.get_ydata(), trajectory.sample_many(t).q[:, j])
            # Measured and predicted torque; the prediction solid where the joint moves.
            for ax, predicted, model in (
                (nominal, result.held_out_nominal, "nominal"),
                (identified, result.held_out_identified, "identified"),
            ):
                lines = {ln.get_label(): ln for ln in ax.get_lines()}
                np.testing.assert_allclose(lines["measured torque"].get_ydata(), held_out.torque[:, j])
                solid = lines[f"{model} model's torque"].get_ydata()
                moving = held_out.rows[:, j]
                np.testing.assert_allclose(solid[moving], predicted[moving, j])
                assert np.isnan(solid[~moving]).all()
                error = 100 * getattr(result.validation, model)[j]
                assert f"{scara.joint_names[j]}: error {error:.3g} %" in ax.get_title(loc="left")
        values, spread = figure.axes[-2:]
        labels = [tick.get_text() for tick in values.get_yticklabels()]
        assert labels == list(parameter_labels(result.base, scara.joint_names))
        assert values.get_xscale() == "log" and spread.get_xscale() == "log"
        relative = np.array([patch.get_x() + patch.get_width() for patch in spread.patches])
        fit = result.weighted
        np.testing.assert_allclose(relative, fit.std / np.abs(fit.values))
    finally:
        matplotlib.pyplot.close(figure)


def test_figure_without_the_robot_draws_no_limits_and_names_no_unit(result):
    figure = build_identification_figure(result)
    try:
        assert len(figure.axes[0].get_lines()) == 1
        assert figure.axes[1].get_ylabel() == "torque [N m or N]"
    finally:
        matplotlib.pyplot.close(figure)


def test_a_given_excitation_is_drawn_as_recorded_and_ordinary_least_squares_without_weights(scara, result):
    figure = build_identification_figure(result._replace(excitation=None, weighted=None), nominal_robot=scara)
    try:
        for j in range(scara.nv):
            line = figure.axes[3 * j].get_lines()[0]
            np.testing.assert_allclose(line.get_xdata(), result.data.t)
            np.testing.assert_allclose(line.get_ydata(), result.data.position[:, j])
        assert "as recorded" in figure.axes[0].get_title(loc="left")
        spread = figure.axes[-1]
        relative = np.array([patch.get_x() + patch.get_width() for patch in spread.patches])
        np.testing.assert_allclose(relative, result.ordinary.std / np.abs(result.ordinary.values))
        labels = figure.legends[0].get_texts()
        assert any("ordinary least squares" in text.get_text() for text in labels)
    finally:
        matplotlib.pyplot.close(figure)


def scaled_excitation(result, robot, share: float):
    """The result with its excitation scaled to reach ``share`` of the room to the nearest limit."""
    move = result.excitation.trajectory
    t = np.linspace(0.0, move.duration, 400)
    excursion = move.sample_many(t).q - move.start
    room = np.minimum(robot.position_upper - move.start, move.start - robot.position_lower)
    scale = share * np.min(room / np.abs(excursion).max(axis=0))
    small = FourierExcitation(move.start, scale * move.sine, scale * move.cosine, move.base_frequency)
    return result._replace(excitation=result.excitation._replace(trajectory=small))


def test_limits_near_the_move_are_drawn(scara, result):
    figure = build_identification_figure(scaled_excitation(result, scara, 0.9), nominal_robot=scara)
    try:
        for j in range(scara.nv):
            limits = sorted(line.get_ydata()[0] for line in figure.axes[3 * j].get_lines()[1:])
            np.testing.assert_allclose(limits, [scara.position_lower[j], scara.position_upper[j]])
    finally:
        matplotlib.pyplot.close(figure)


def test_limits_far_from_the_move_are_written_not_drawn(scara, result):
    """A move a twentieth of the room: its limits would flatten it to a line, so the title says them instead."""
    figure = build_identification_figure(scaled_excitation(result, scara, 0.05), nominal_robot=scara)
    try:
        for j in range(scara.nv):
            excitation = figure.axes[3 * j]
            assert len(excitation.get_lines()) == 1
            low, high = scara.position_lower[j], scara.position_upper[j]
            expected = (
                f"limits ±{high:.3g} rad, off scale" if np.isclose(low, -high) else f"limits {low:.3g}, {high:.3g} rad"
            )
            assert expected in excitation.get_title(loc="left")
    finally:
        matplotlib.pyplot.close(figure)


def test_png_is_written_completely(scara, result, tmp_path):
    path = identification_figure(result, tmp_path / "identification.png", nominal_robot=scara)
    assert path == tmp_path / "identification.png"
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC) and data[-8:-4] == b"IEND"
    image = matplotlib.image.imread(path)
    assert image.shape[0] > 400 and image.shape[1] > 1500
    assert [p.name for p in tmp_path.iterdir()] == ["identification.png"]


@pytest.mark.parametrize(
    "change, name, match",
    [
        ({"held_out": None}, "fig.png", "no held-out move to draw"),
        ({"held_out_identified": None}, "fig.png", "no held-out move to draw"),
        ({}, "fig.jpg", r"figure must end in \.png, \.svg, \.pdf"),
        ({}, "missing/fig.png", "does not exist"),
    ],
)
def test_bad_input_writes_nothing(scara, result, tmp_path, change, name, match):
    with pytest.raises(InvalidArgument, match=match):
        identification_figure(result._replace(**change), tmp_path / name, nominal_robot=scara)
    assert list(tmp_path.iterdir()) == []


def test_another_arms_robot_is_refused(scara4, result, tmp_path):
    with pytest.raises(InvalidArgument, match=r"nominal_robot has joints .*; the result is of \['joint1', 'joint2'\]"):
        identification_figure(result, tmp_path / "fig.png", nominal_robot=scara4)
    assert list(tmp_path.iterdir()) == []


def test_missing_matplotlib_names_the_pip_line(scara, result, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises ImportError
    with pytest.raises(MissingDependency, match=re.escape("pip install 'scara_pin[plot]'")):
        identification_figure(result, tmp_path / "fig.png", nominal_robot=scara)
    assert list(tmp_path.iterdir()) == []


def test_parameter_labels_number_the_joints_and_cut_long_combinations():
    names = ("Izz[shoulder]", "m[elbow]", "mx[elbow]", "armature[shoulder]", "viscous[elbow]", "coulomb[shoulder]")
    base = BaseParameters(
        names,
        independent=np.array([0, 4, 5]),
        dependent=np.array([1, 2, 3]),
        combination=np.array([[0.0625, -0.5, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        tolerance=1e-8,
    )
    assert parameter_labels(base, ("shoulder", "elbow")) == ("Izz1 + 0.0625 m2 - 0.5 mx2 ... (+1)", "fv2", "fc1")
    assert parameter_labels(base, ("shoulder", "elbow"), terms=4)[0] == "Izz1 + 0.0625 m2 - 0.5 mx2 + Ia1"


# ---------------------------------------------------------------------------------------- the progress
class Clock:
    """A clock the test moves by hand [s]."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_lines_come_every_interval_and_the_last_count_on_close():
    stream, clock = io.StringIO(), Clock()
    progress = SearchProgress(500, stream=stream, interval=3.0, bar=False, clock=clock)
    for count, seconds in ((100, 1.0), (200, 2.9), (300, 3.1), (400, 4.0)):
        clock.now = 100.0 + seconds
        progress(count, 10.0 - count / 100)
    clock.now = 107.0
    with progress:
        pass
    progress.close()  # a second close writes nothing more
    assert stream.getvalue().splitlines() == [
        "excitation search: 300/500 candidates, best condition number 7 (3 s)",
        "excitation search: 400/500 candidates, best condition number 6 (7 s)",
    ]


def test_the_search_reports_to_it(scara):
    from scara_pin.identification import design_excitation

    stream = io.StringIO()
    with SearchProgress(200, stream=stream, interval=0.0) as progress:
        design = design_excitation(scara, base_frequency=0.25, max_evaluations=200, seed=4, progress=progress)
    lines = stream.getvalue().splitlines()
    assert [line.split(":")[1].split(",")[0] for line in lines] == [" 100/200 candidates", " 200/200 candidates"]
    assert progress.condition >= design.condition_after * 0.5  # the search's best, before the final shrink


def test_a_bar_where_tqdm_and_a_terminal_are(monkeypatch):
    pytest.importorskip("tqdm")

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    terminal = Terminal()
    with SearchProgress(300, stream=terminal) as progress:
        assert progress.uses_bar
        progress(100, 12.5)
        progress(300, 9.25)
    assert "300/300" in terminal.getvalue() and "best condition number 9.25" in terminal.getvalue()
    assert not SearchProgress(300, stream=io.StringIO()).uses_bar  # a file or a pipe: lines


def test_without_tqdm_lines_and_a_bar_asked_for_names_the_pip_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm", None)

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert not SearchProgress(300, stream=Terminal()).uses_bar
    with pytest.raises(MissingDependency, match=re.escape("pip install 'scara_pin[study]'")):
        SearchProgress(300, bar=True, stream=Terminal())


@pytest.mark.parametrize(
    "total, interval, match",
    [
        (0, 1.0, "total must be a whole number >= 1"),
        (2.5, 1.0, "total"),
        (10, -1.0, "interval must be"),
        (10, float("nan"), "interval must be"),
    ],
)
def test_bad_progress_settings_are_refused(total, interval, match):
    with pytest.raises(InvalidArgument, match=match):
        SearchProgress(total, interval=interval, bar=False)
