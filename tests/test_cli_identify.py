"""``scara-pin identify`` and ``--model``: a short identification on the realistic SCARA, its use, and bad input."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import math

import numpy as np
import pytest

from scara_pin.cli import main
from scara_pin.identification import ArmModel, FourierExcitation, load_log, load_model, save_log, save_model

# A short, cheap excitation (2 s, 100 candidates): enough for the realistic SCARA's 11 base parameters.
IDENTIFY = ["identify", "--plant", "realistic", "--base-frequency", "0.5", "--evaluations", "100"]


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """The realistic SCARA identified through the CLI: (folder, printed text)."""
    folder = tmp_path_factory.mktemp("identify")
    out = io.StringIO()  # capsys is function-scoped: the module's run prints into this
    with contextlib.redirect_stdout(out):
        code = main([*IDENTIFY, "--out", str(folder / "scara.toml"), "--log", str(folder / "run.npz")])
    assert code == 0
    return folder, out.getvalue()


def held_out(text: str) -> dict[str, tuple[float, float]]:
    """Per joint, the printed (nominal, identified) held-out errors [%]."""
    rows = {}
    for line in text.splitlines():
        if "nominal" in line and "identified" in line:
            name, rest = line.strip().split(": ", 1)
            numbers = [float(word) for word in rest.replace(",", " ").split() if word.replace(".", "").isdigit()]
            rows[name] = (numbers[0], numbers[1])
    return rows


def test_identify_reports_the_figures_and_writes_a_model_and_its_log(identified, scara):
    folder, text = identified
    assert "base regressor condition number" in text
    before, after = (float(x) for x in text.split("condition number ")[1].split(" (")[0].split(" -> "))
    assert after < before
    assert "11 base parameters (of 28" in text and "torque: applied" in text and "Butterworth" in text
    errors = held_out(text)
    assert set(errors) == {"joint1", "joint2"}
    # The nominal URDF misses the heavier links, armature and friction by tens of %; the identified model not.
    assert all(nominal > 30 and identified < 8 for nominal, identified in errors.values()), errors
    model = load_model(folder / "scara.toml", scara)
    np.testing.assert_allclose(
        np.array(model.validation["identified_error"]) * 100, [e[1] for e in errors.values()], atol=0.01
    )
    assert model.friction.coulomb.min() > 0  # the realistic plant's friction was found
    log = load_log(folder / "run.npz", scara.nv)
    assert log.t.size > 2000


def max_error(argv: list[str], capsys) -> float:
    assert main([*argv, "--json"]) == 0
    return max(json.loads(capsys.readouterr().out)["max_abs_position_error"])


@pytest.mark.parametrize("controller, floor", [("ct", 2.5), ("vs-eq", 1.3)])
def test_the_identified_model_tracks_the_true_plant_closer_than_the_urdf(identified, capsys, controller, floor):
    folder, _ = identified
    run = ["simulate", "--controller", controller, "--plant", "realistic"]
    nominal = max_error(run, capsys)
    with_model = max_error([*run, "--model", str(folder / "scara.toml")], capsys)
    assert nominal / with_model >= floor, (nominal, with_model)


def test_identify_from_a_log_gives_the_same_model_without_running(identified, tmp_path, capsys, scara):
    folder, _ = identified
    assert main(["identify", "--from-log", str(folder / "run.npz"), "--out", str(tmp_path / "again.toml")]) == 0
    again, first = load_model(tmp_path / "again.toml", scara), load_model(folder / "scara.toml", scara)
    np.testing.assert_allclose(again.parameters(), first.parameters(), rtol=1e-6, atol=1e-9)


def test_payload_alone_on_the_known_arm_within_2_percent(tmp_path, capsys, scara):
    save_model(ArmModel.of_robot(scara), tmp_path / "arm.toml")
    argv = ["identify", "--payload", "--model", str(tmp_path / "arm.toml"), "--payload-mass", "2.5"]
    assert main([*argv, "--out", str(tmp_path / "loaded.toml")]) == 0
    assert "tool load from a 2 s move: mass" in capsys.readouterr().out
    loaded = load_model(tmp_path / "loaded.toml", scara)
    assert loaded.load is not None and abs(loaded.load.mass - 2.5) <= 0.02 * 2.5
    assert np.linalg.norm(loaded.load.center) <= 5e-3  # the option's load sits at the tool frame's origin


@pytest.mark.skipif(
    importlib.util.find_spec("scara_pin.viz.identification") is None,
    reason="scara_pin.viz.identification (the --plot figure) is not in this version yet",
)
def test_plot_writes_the_figure(identified, tmp_path, capsys):
    assert main([*IDENTIFY, "--out", str(tmp_path / "m.toml"), "--plot", str(tmp_path / "fig.png")]) == 0
    assert (tmp_path / "fig.png").stat().st_size > 10_000
    # From a log without its held-out move there is nothing to draw: one line, nothing written.
    folder, _ = identified
    argv = ["identify", "--from-log", str(folder / "run.npz"), "--out", str(tmp_path / "n.toml")]
    assert main([*argv, "--plot", str(tmp_path / "g.png")]) == 2
    assert "no held-out move" in capsys.readouterr().err
    assert not (tmp_path / "n.toml").exists() and not (tmp_path / "g.png").exists()


# ------------------------------------------------------------------------------------ bad input
def broken_logs(folder, tmp_path) -> dict[str, str]:
    log = load_log(folder / "run.npz")
    position = log.position.copy()
    position[1234, 1] = math.nan
    paths = {
        "nan": save_log(log._replace(position=position), tmp_path / "nan.npz"),
        "truncated": save_log(log._replace(torque=log.torque[:-40]), tmp_path / "truncated.npz"),
    }
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    paths["junk"] = tmp_path / "junk.npz"
    return {key: str(path) for key, path in paths.items()}


@pytest.mark.parametrize(
    "kind, message",
    [
        ("nan", "position is not finite at sample 1234"),
        ("truncated", "torque has shape"),
        ("junk", "cannot read it as a motion log"),
    ],
)
def test_a_bad_log_is_one_line_and_writes_nothing(identified, tmp_path, capsys, kind, message):
    folder, _ = identified
    path = broken_logs(folder, tmp_path)[kind]
    assert main(["identify", "--from-log", path, "--out", str(tmp_path / "m.toml")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "m.toml").exists()


def test_a_log_where_a_joint_did_not_move_names_its_parameters(tmp_path, capsys, scara):
    from scara_pin.identification import design_excitation, record_move

    design = design_excitation(scara, base_frequency=0.5, max_evaluations=20).trajectory
    still = FourierExcitation(design.start, design.sine * [[1.0], [0.0]], design.cosine * [[1.0], [0.0]], 0.5)
    save_log(record_move(scara, scara.with_armature([0.05, 0.02]), still), tmp_path / "still.npz")
    assert main(["identify", "--from-log", str(tmp_path / "still.npz"), "--out", str(tmp_path / "m.toml")]) == 2
    err = capsys.readouterr().err
    assert "joint2" in err and "viscous[joint2]" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "m.toml").exists()


def weak_urdf(tmp_path):
    """The SCARA whose vertical axis cannot lift its own weight with room to move."""
    from scara_pin.models.scara import urdf_string

    text = urdf_string()
    start = text.index('effort="', text.index('name="joint3"'))
    end = text.index('"', start + 8)
    path = tmp_path / "weak.urdf"
    path.write_text(text[:start] + 'effort="50' + text[end:])
    return path


def test_an_excitation_that_cannot_fit_the_limits_is_one_line(tmp_path, capsys):
    path = weak_urdf(tmp_path)
    argv = ["identify", "--robot", str(path), "--lock", "joint4", "--evaluations", "20", "--base-frequency", "0.5"]
    assert main([*argv, "--out", str(tmp_path / "m.toml")]) == 2
    err = capsys.readouterr().err
    assert "no excitation of this shape fits 50% of the effort limits: joint joint3" in err, err
    assert not (tmp_path / "m.toml").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["identify", "--out", "m.npz"], "--out must end in .toml"),
        (["identify", "--payload", "--out", "m.toml"], "--payload needs --model"),
        (["identify", "--validation-log", "v.npz", "--out", "m.toml"], "--validation-log goes with --from-log"),
        (["identify", "--evaluations", "0", "--out", "m.toml"], "--evaluations must be a whole number >= 1"),
        (["identify", "--guard", "nan", "--out", "m.toml"], "--guard must be a finite number >= 0 [s], got nan"),
        (["identify", "--guard", "-0.1", "--out", "m.toml"], "--guard must be a finite number >= 0 [s], got -0.1"),
    ],
)
def test_bad_options_are_one_line(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "edit, message",
    [
        (None, "for joints ['shoulder_pan_joint'"),  # a UR5's model on the SCARA
        (("mass = ", "mass = -"), "is negative"),
        (("[friction]", "[friction"), "not a TOML file"),
    ],
)
@pytest.mark.parametrize("command", ["simulate", "compare"])
def test_a_model_file_for_another_arm_or_broken_is_one_line(tmp_path, capsys, scara, load, edit, message, command):
    path = tmp_path / "model.toml"
    save_model(ArmModel.of_robot(load("ur5") if edit is None else scara), path)
    if edit is not None:
        path.write_text(path.read_text().replace(*edit, 1))
    argv = [command, "--model", str(path), "--out" if command == "simulate" else "--json"]
    argv += [str(tmp_path / "run.npz")] if command == "simulate" else []
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "run.npz").exists()


def test_without_cvxpy_the_consistent_estimate_is_refused_before_the_move(tmp_path, capsys, monkeypatch):
    """The main job's install has no cvxpy: identify says so at once, not after a 10 s move."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "cvxpy" else real(name, *a))
    out = tmp_path / "m.toml"
    assert main([*IDENTIFY, "--out", str(out)]) == 2
    err = capsys.readouterr()
    assert "pip install 'scara_pin[identify]'" in err.err and "--no-consistent" in err.err
    assert "excitation:" not in err.out  # refused before the search and the move
    assert not out.exists()


@pytest.mark.parametrize(
    ("frequency", "match"),
    [
        ("nan", "finite number > 0"),
        ("-1", "finite number > 0"),
        ("1e9", "at or past the estimate's 20 Hz filter: give at most 4 Hz"),
        ("1.5", "0.667 s move; the estimate drops 0.5 s at each end and needs 2 s"),
    ],
)
def test_a_base_frequency_the_estimate_cannot_use_is_refused_before_the_move(tmp_path, capsys, frequency, match):
    out = tmp_path / "m.toml"
    assert main(["identify", "--base-frequency", frequency, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_the_library_design_refuses_a_base_frequency_that_is_not_a_positive_number(scara):
    from scara_pin.errors import InvalidArgument
    from scara_pin.identification import design_excitation

    for bad in (math.nan, 0.0, -0.1, math.inf, "0.1"):
        with pytest.raises(InvalidArgument, match="base_frequency must be a finite number > 0"):
            design_excitation(scara, base_frequency=bad, max_evaluations=5)


@pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy is not installed (the ros extra)")
@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--start-tolerance", "nan", "--start-tolerance must be a finite number >= 0, got nan"),
        ("--wait-for-states", "-1", "--wait-for-states must be a finite number > 0 [s], got -1.0"),
        ("--stale-periods", "0", "--stale-periods must be a whole number >= 1, got 0"),
    ],
)
def test_identify_over_ros_refuses_a_bad_wait_or_start_check_before_any_node(tmp_path, capsys, option, value, message):
    """The checks ``ros-controller`` makes of the same options (a NaN tolerance let any start through)."""
    out = tmp_path / "m.toml"
    assert main(["identify", "--ros", option, value, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


@pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy is not installed (the ros extra)")
@pytest.mark.parametrize(("option", "value"), [("--state-topic", "1bad"), ("--command-topic", "a b")])
def test_identify_over_ros_names_a_bad_topic_before_any_node(tmp_path, capsys, option, value):
    out = tmp_path / "m.toml"
    assert main(["identify", "--ros", option, value, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{option} '{value}' is not a valid ROS 2 topic name" in err and "Traceback" not in err
    assert not out.exists()
