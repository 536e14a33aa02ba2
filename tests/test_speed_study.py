"""The speed study (compare --speed-scale) and the scenario / CLI surfaces of tool paths and fast moves."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from scara_pin.cli import main
from scara_pin.errors import InvalidArgument, InvalidScenario
from scara_pin.scenario import ReferenceSpec, Scenario, load_scenario, scenario_from_dict
from scara_pin.studies import compare, grid
from scara_pin.studies.speed import fastest_within, motor_speed_limits

PICK = ReferenceSpec(
    start=(0.3, 1.2),
    tool_path=({"position": [0.35, 0.1]}, {"position": [0.30, -0.15], "via": [0.40, -0.05]}),
)


def row(controller, speed, error, mass=1.0):
    return {
        "controller": controller,
        "speed_scale": speed,
        "mass_scale": mass,
        "plant": "ideal",
        "tool_max_position_error_mm": error,
    }


def test_fastest_within_counts_a_speed_only_if_every_slower_one_kept_the_tolerance():
    rows = [
        row("vs", 0.5, 0.2),
        row("vs", 2.0, 0.9),
        row("vs", 1.0, 0.5),  # out of order on purpose
        row("vs", 3.0, 4.0),
        row("pd", 0.5, 1.5),
        row("pd", 1.0, 0.8),  # within, but a slower speed was not
        row("ct", 0.5, 0.1, mass=2.0),
        row("ct", 1.0, math.nan, mass=2.0),  # a NaN error never counts as within
    ]
    out = {(e["controller"], e["mass_scale"]): e for e in fastest_within(rows, tolerance_mm=1.0)}
    assert out["vs", 1.0]["fastest_speed"] == 2.0 and out["vs", 1.0]["tool_error_mm"] == 0.9
    assert out["pd", 1.0]["fastest_speed"] is None
    assert out["ct", 2.0]["fastest_speed"] == 0.5


@pytest.mark.parametrize("tolerance", [0.0, -1.0, math.nan, math.inf, "1"])
def test_fastest_within_rejects_bad_tolerances(tolerance):
    with pytest.raises(InvalidArgument, match="tolerance must be a finite number > 0"):
        fastest_within([row("vs", 1.0, 0.1)], tolerance)


@pytest.mark.parametrize("speeds", [[0.0], [-1.0], [math.nan], [math.inf], [], ["2"]])
def test_grid_rejects_bad_speed_scales(speeds):
    with pytest.raises(InvalidArgument, match="speed scales must be finite numbers > 0"):
        grid(Scenario(), ["pd"], [1.0], speeds)


def test_grid_is_controller_then_speed_then_mass():
    cells = grid(Scenario(), ["pd", "vs"], [1.0, 2.0], [0.5, 1.5])
    assert [(c.controller, c.reference.speed_scale, c.mass_scale) for c in cells] == [
        (controller, speed, mass) for controller in ("pd", "vs") for speed in (0.5, 1.5) for mass in (1.0, 2.0)
    ]


def test_speed_rows_carry_the_scale_and_the_gains_of_the_planned_move():
    rows = compare(
        dataclasses.replace(Scenario(robot="ur5", hold=0.05, controller="vs-eq")),
        ["vs-eq", "pd"],
        [1.0],
        speed_scales=[0.5, 2.0],
    )
    assert [(r["controller"], r["speed_scale"]) for r in rows] == [
        ("vs-eq", 0.5),
        ("vs-eq", 2.0),
        ("pd", 0.5),
        ("pd", 2.0),
    ]
    # The move at x2 takes a quarter of the move at x0.5.
    assert rows[1]["reference_duration"] == pytest.approx(rows[0]["reference_duration"] / 4, rel=1e-12)
    # The gains come from the move as planned, whatever the speed it is run at.
    assert rows[0]["parameters"] == rows[1]["parameters"]
    # PD's tool error grows with speed on this arm.
    assert rows[3]["tool_max_position_error_mm"] > rows[2]["tool_max_position_error_mm"]


def test_motor_limits_of_a_time_optimal_move_are_speed_one():
    limits = motor_speed_limits(Scenario(reference=ReferenceSpec(kind="time-optimal")))
    assert limits.at_share == pytest.approx(1.0, abs=1e-6)
    # Joint 1 at 90 % of its velocity limit; 100 % is 1 / 0.9 faster.
    assert limits.binding == "velocity of joint1"
    assert limits.at_limit == pytest.approx(1 / 0.9, rel=1e-6)


def test_the_papers_move_is_near_joint1s_velocity_limit():
    # LSPB (24): the blends meet at sqrt(a D) = sqrt(8) = 2.83 rad/s on joint 1, limit 3.0 rad/s (Table A2).
    limits = motor_speed_limits(Scenario())
    assert limits.at_limit == pytest.approx(3.0 / math.sqrt(8.0), rel=1e-3)  # the 1 ms samples straddle the peak


def test_a_tool_path_scenario_round_trips_and_runs():
    scenario = Scenario(reference=PICK, controller="vs-eq", hold=0.05)
    assert scenario_from_dict(scenario.as_dict()) == scenario
    simulation = scenario.build()
    assert simulation.reference.duration > 0
    faster = dataclasses.replace(scenario, reference=dataclasses.replace(PICK, speed_scale=2.0)).build()
    assert faster.reference.duration == pytest.approx(simulation.reference.duration / 2, rel=1e-12)
    np.testing.assert_allclose(faster.controller.parameters()["k1"], simulation.controller.parameters()["k1"])


def test_a_tool_path_scenario_file(tmp_path):
    path = tmp_path / "pick.toml"
    path.write_text(
        """
controller = "vs-eq"
[reference]
kind = "time-optimal"
start = [0.3, 1.2]
tool_path = [ { position = [0.35, 0.1] }, { position = [0.30, -0.15], via = [0.40, -0.05] } ]
"""
    )
    scenario = load_scenario(path)
    assert scenario.reference.tool_path[1].via == (0.40, -0.05)
    assert scenario.build().reference.duration > 0


@pytest.mark.parametrize(
    ("reference", "match"),
    [
        ({"tool_path": []}, "tool_path is empty"),
        ({"tool_path": "up"}, "must be a list of pose tables"),
        ({"tool_path": [{"via": [0.3, 0.1]}]}, "needs a position"),
        ({"tool_path": [{"position": [0.3, 0.1], "speed": 1}]}, "needs a position and may have"),
        ({"tool_path": [{"position": [0.3]}]}, "2 or 3 finite numbers"),
        ({"tool_path": [{"position": [0.3, float("nan")]}]}, "2 or 3 finite numbers"),
        ({"tool_path": [{"position": [0.3, 0.1], "orientation": [1, 2]}]}, "a yaw or .roll, pitch, yaw."),
        ({"tool_path": [{"position": [0.3, 0.1]}], "goal": [1.0, 1.0]}, "give one of"),
        ({"tool_path": [{"position": [0.3, 0.1]}], "kind": "jerk-limited"}, "not jerk-limited"),
        ({"kind": "fast"}, "unknown reference.kind 'fast'; known: lspb, quintic, jerk-limited, time-optimal"),
        ({"kind": "time-optimal", "max_velocity": 1.0}, "does not apply to a time-optimal move"),
        ({"jerk": 10.0}, "jerk applies to kind 'jerk-limited' only"),
        ({"speed_scale": 0}, "speed_scale must be a finite number > 0"),
        ({"speed_scale": float("nan")}, "speed_scale must be a finite number > 0"),
        ({"speed_scale": -2}, "speed_scale must be a finite number > 0"),
        ({"speed_scale": 1e300}, "speed_scale must be a finite number > 0 and <= 1000"),
        ({"tool_speed": 1e300}, r"tool_speed must be a number in \[1e-06, 10000\]"),
        ({"tool_speed": 0.0}, "tool_speed must be a number in"),
        ({"tool_speed": "fast"}, "tool_speed must be a number in"),
    ],
)
def test_bad_reference_tables_are_one_clear_error(reference, match):
    with pytest.raises(InvalidScenario, match=match):
        scenario_from_dict({"reference": reference})


def test_a_zero_length_joint_segment_of_a_time_optimal_move():
    spec = ReferenceSpec(kind="time-optimal", start=(0.0, 0.0), waypoints=((1.0, 1.0), (1.0, 1.0)))
    with pytest.raises(InvalidScenario, match="segment 2 has zero length"):
        Scenario(reference=spec).build()


def test_compare_speed_study_table_and_json(capsys, tmp_path):
    argv = ["compare", "--controllers", "pd,vs-eq", "--speed-scale", "0.5,1", "--hold", "0.05", "--tolerance", "5"]
    figure = tmp_path / "speed.png"
    assert main([*argv, "--plot", str(figure)]) == 0
    out = capsys.readouterr().out
    assert "the motors allow it up to speed x0.955" in out  # joint 1's velocity at 90 % of 3 rad/s
    assert "fastest tested speed keeping the tool within 5 mm" in out
    assert "pd           mass x1: x0.5" in out  # PD: 3.7 mm at x0.5, 14.7 mm at x1
    assert "vs-eq        mass x1: x1" in out
    assert figure.stat().st_size > 10_000
    assert main([*argv, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["speed_scale"] for r in rows] == [0.5, 1.0, 0.5, 1.0]
    assert all("tool_max_position_error_mm" in r for r in rows)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["compare", "--speed-scale", "0"], "speed scales must be finite numbers > 0"),
        (["compare", "--speed-scale", "1,nan"], "speed scales must be finite numbers > 0"),
        (["compare", "--speed-scale", "-1"], "speed scales must be finite numbers > 0"),
        (["compare", "--speed-scale", "1e9"], "speed scales must be finite numbers > 0 and <= 1000"),
        (["compare", "--speed-scale", "fast"], "expected a number"),
        (["compare", "--speed-scale", "1", "--tolerance", "0"], "--tolerance must be a finite number > 0"),
        (["simulate", "--speed-scale", "0"], "speed_scale must be a finite number > 0"),
        (["simulate", "--start", "0.3,1.2", "--tool-pose", "0.51,0"], "tool pose 1 .* is out of reach"),
        (["simulate", "--start", "0.3,1.2", "--tool-pose", "0.8,0.1"], "tool pose 1 .* is outside the workspace"),
        (["simulate", "--start", "0.3,1.2", "--tool-pose", "0.25651842,0.3232538"], "zero length"),
        (["simulate", "--tool-pose", "1"], "a tool pose is X,Y or X,Y,Z"),
        (["simulate", "--kind", "warp"], "invalid choice"),
    ],
)
def test_bad_speed_and_path_input_is_one_line_and_exit_2(argv, match, capsys, tmp_path):
    import re

    out = tmp_path / "run.npz"
    code = main([*argv, "--out", str(out)]) if argv[0] == "simulate" else main(argv)
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(match, err), err
    assert not out.exists()  # nothing written half


def test_simulate_reports_a_time_optimal_moves_duration(capsys):
    assert main(["simulate", "--kind", "time-optimal", "--controller", "vs-eq", "--hold", "0.05"]) == 0
    # The paper's endpoints, joint 1 at 90 % of 3 rad/s or half its 333 N m: 0.8136 s (TOPP-RA).
    assert "reference: time-optimal move, 0.8136 s" in capsys.readouterr().out


def test_a_tuned_scenario_file_keeps_its_tool_path(tmp_path):
    from scara_pin.studies.tune import scenario_toml, write_scenario

    scenario = Scenario(reference=dataclasses.replace(PICK, kind="quintic", speed_scale=1.5), controller="vs-eq")
    path = write_scenario(tmp_path / "tuned.toml", scenario_toml(scenario, {"k1": [12.0, 9.0]}))
    again = load_scenario(path)
    assert again.reference == scenario.reference
    assert again.gains == {"k1": (12.0, 9.0)}
