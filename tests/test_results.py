"""Results and metrics: saving is complete or absent, metrics match their definitions."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from scara_pin import InvalidArgument
from scara_pin.metrics import tracking_metrics
from scara_pin.results import load_result, save_csv, save_npz
from scara_pin.scenario import Scenario


@pytest.fixture(scope="module")
def run():
    return Scenario(controller="pd", hold=0.1).build().run()


def test_npz_round_trip_keeps_arrays_and_metadata(run, tmp_path):
    path = save_npz(run, tmp_path / "run.npz")
    back = load_result(path)
    for field in dataclasses.fields(run):
        a, b = getattr(run, field.name), getattr(back, field.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        elif field.name in ("reference", "position_limits"):
            for x, y in zip(a, b, strict=True):
                np.testing.assert_array_equal(x, y)
        elif field.name != "joint_names":
            assert a == b, field.name
    assert back.metadata["scenario"]["controller"] == "pd"


def test_scenario_in_metadata_reproduces_the_run(run):
    from scara_pin.scenario import scenario_from_dict

    again = scenario_from_dict(run.metadata["scenario"]).build().run()
    np.testing.assert_array_equal(again.q, run.q)


def test_failed_save_leaves_nothing(run, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(InvalidArgument, match=r"cannot write '.*run.npz': disk full"):
        save_npz(run, tmp_path / "run.npz")
    assert list(tmp_path.iterdir()) == []


def test_csv_has_one_row_per_tick(run, tmp_path):
    path = save_csv(run, tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# robot=scara controller=pd")
    assert lines[2].split(",")[:3] == ["t", "q_joint1", "q_joint2"]
    assert len(lines) == 3 + run.t.size


def test_load_rejects_other_files(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(InvalidArgument, match="not a scara_pin result"):
        load_result(tmp_path / "other.npz")
    with pytest.raises(InvalidArgument, match="no result file"):
        load_result(tmp_path / "missing.npz")


def test_metrics_follow_their_definitions(run):
    metrics = tracking_metrics(run)
    error = run.position - run.reference.q
    np.testing.assert_allclose(metrics.max_abs_position_error, np.abs(error).max(axis=0))
    np.testing.assert_allclose(metrics.rms_position_error, np.sqrt((error**2).mean(axis=0)))
    tv = sum(np.abs(run.tau[k + 1] - run.tau[k]) for k in range(run.t.size - 1))
    np.testing.assert_allclose(metrics.torque_total_variation, tv)
    np.testing.assert_allclose(metrics.final_position_error, error[-1])


# ------------------------------------------------------------------- files that are not results
def saved_arrays(path):
    with np.load(path) as archive:
        return {key: archive[key] for key in archive.files}


def rewrite(path, **changes):
    arrays = saved_arrays(path)
    arrays.update(changes)
    for key in [k for k, v in changes.items() if v is None]:
        del arrays[key]
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})
    return path


def huge_member(path):
    """An archive whose 'tau' member declares a terabyte-sized shape in a few bytes."""
    import io
    import zipfile

    arrays = saved_arrays(path)
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**7, 10**5)})
    with zipfile.ZipFile(path, "w") as archive:
        for key, value in arrays.items():
            if key == "tau":
                archive.writestr("tau.npy", b"\x93NUMPY\x01\x00" + header.getvalue()[8:] + b"\x00" * 64)
            else:
                buffer = io.BytesIO()
                np.save(buffer, value)
                archive.writestr(f"{key}.npy", buffer.getvalue())
    return path


@pytest.mark.parametrize(
    "damage, match",
    [
        (lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]) and p, "not a complete .npz archive"),
        (lambda p: np.save(p.with_suffix(".npy"), np.zeros(3)) or p.with_suffix(".npy"), "not a complete .npz"),
        (lambda p: rewrite(p, header=np.array(json.dumps([1, 2]))), "the header is not a JSON object"),
        (lambda p: rewrite(p, header=np.zeros(3)), "the header is not a JSON text"),
        (lambda p: rewrite(p, header=np.array("{not json")), "not a scara_pin result file"),
        (lambda p: rewrite(p, v=None), r"missing arrays \['v'\]"),
        (lambda p: rewrite(p, tau=np.zeros((3, 2))), r"tau has shape \(3, 2\), expected \(\d+, 2\)"),
        (lambda p: rewrite(p, t=np.zeros((2, 2))), r"t has shape \(2, 2\), expected \(N,\)"),
        (lambda p: rewrite(p, tau=np.full(saved_arrays(p)["tau"].shape, "a")), "tau has dtype <U1, expected numbers"),
        (huge_member, "member 'tau.npy' declares \\(10000000, 100000\\), more data than it holds"),
        (lambda p: p.parent, "is a folder, not a result file"),
    ],
)
def test_view_input_that_is_not_a_result_is_one_line(run, tmp_path, damage, match):
    path = save_npz(run, tmp_path / "run.npz")
    target = damage(path)
    with pytest.raises(InvalidArgument, match=match) as info:
        load_result(target)
    assert "\n" not in str(info.value)


def test_header_with_a_missing_key_is_named(run, tmp_path):
    path = save_npz(run, tmp_path / "run.npz")
    header = json.loads(str(saved_arrays(path)["header"]))
    del header["joint_names"]
    rewrite(path, header=np.array(json.dumps(header)))
    with pytest.raises(InvalidArgument, match="header key 'joint_names' missing"):
        load_result(path)


# ------------------------------------------------------------------------------ the tool path
@pytest.fixture(scope="module")
def tool_run(run):
    from scara_pin import load_robot
    from scara_pin.metrics import with_tool_path

    return with_tool_path(run, load_robot("scara"))


def test_tool_path_round_trips_through_npz(tool_run, tmp_path):
    back = load_result(save_npz(tool_run, tmp_path / "run.npz"))
    assert back.tool is not None and back.tool.frame == "link4"
    for a, b in zip(tool_run.tool[1:], back.tool[1:], strict=True):
        np.testing.assert_array_equal(a, b)
    header = json.loads(str(saved_arrays(tmp_path / "run.npz")["header"]))
    assert header["format_version"] == 3 and header["tool_frame"] == "link4"


def test_version_1_files_still_load_without_a_tool_path(run, tmp_path):
    path = save_npz(run, tmp_path / "old.npz")
    header = json.loads(str(saved_arrays(path)["header"]))
    header["format_version"] = 1
    rewrite(path, header=np.array(json.dumps(header)))
    back = load_result(path)
    assert back.tool is None
    np.testing.assert_array_equal(back.q, run.q)


def test_unknown_format_versions_are_named(run, tmp_path):
    path = save_npz(run, tmp_path / "run.npz")
    header = json.loads(str(saved_arrays(path)["header"]))
    header["format_version"] = 4
    rewrite(path, header=np.array(json.dumps(header)))
    with pytest.raises(InvalidArgument, match="has result format 4; this version reads 1, 2, 3"):
        load_result(path)


@pytest.mark.parametrize(
    "damage, match",
    [
        (lambda p: rewrite(p, tool_rotation=None), r"a tool path needs a header key 'tool_frame'"),
        (lambda p: rewrite(p, tool_position=np.zeros((4, 3))), r"tool_position has shape \(4, 3\), expected"),
        (lambda p: rewrite(p, tool_desired_rotation=np.zeros((2, 3))), r"tool_desired_rotation has shape \(2, 3\)"),
    ],
)
def test_a_broken_tool_path_is_one_line(tool_run, tmp_path, damage, match):
    path = save_npz(tool_run, tmp_path / "run.npz")
    with pytest.raises(InvalidArgument, match=match):
        load_result(damage(path))


def test_tool_path_arrays_without_the_frame_name_are_refused(tool_run, run, tmp_path):
    path = save_npz(run, tmp_path / "run.npz")
    rewrite(path, **{f"tool_{name}": getattr(tool_run.tool, name) for name in tool_run.tool._fields[1:]})
    with pytest.raises(InvalidArgument, match="a tool path needs a header key 'tool_frame'"):
        load_result(path)


def test_csv_carries_the_tool_in_mm_and_mrad(tool_run, tmp_path):
    lines = save_csv(tool_run, tmp_path / "run.csv").read_text().splitlines()
    assert lines[2].startswith("# tool_frame=link4")
    columns = lines[3].split(",")
    assert columns[-8:] == [
        "tool_x",
        "tool_y",
        "tool_z",
        "tool_x_ref",
        "tool_y_ref",
        "tool_z_ref",
        "tool_position_error_mm",
        "tool_orientation_error_mrad",
    ]
    table = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=4)
    np.testing.assert_allclose(table[:, -2], 1e3 * tool_run.tool.position_error_norm)
    np.testing.assert_allclose(table[:, -1], 1e3 * tool_run.tool.orientation_error)


# ------------------------------------------------- build_result: one assembly for every run
def result_of(robot, coordinates, tau=None, reference_start=None):
    """``build_result`` on a hand-made log through ``coordinates`` (ticks x nv) at 1 ms."""
    from scara_pin.results import build_result
    from scara_pin.trajectories import Reference

    coordinates = np.asarray(coordinates, dtype=float)
    ticks = coordinates.shape[0]
    desired = coordinates.copy()
    if reference_start is not None:
        desired[:] = reference_start
    zeros = np.zeros_like(coordinates)
    return build_result(
        robot,
        controller="test",
        t=1e-3 * np.arange(ticks),
        q=robot.configuration(coordinates),
        v=zeros,
        reference=Reference(desired, zeros, zeros),
        tau=zeros if tau is None else np.asarray(tau, dtype=float),
        sigma=None,
        effort_limit=robot.effort_limit,
        control_period=1e-3,
        plant_step=1e-3,
        integrator="rk4",
        wall_time_s=1.0,
        parameters={},
        metadata={},
    )


def test_build_result_unwraps_continuous_joints_on_the_references_turn(load):
    robot = load("kinova")  # continuous joints, stored as (cos, sin) in q
    joint = int(robot.continuous_joints[0])
    angles = np.linspace(3.0, 3.6, 7)  # crosses pi, where atan2 jumps to -pi
    coordinates = np.zeros((7, robot.nv))
    coordinates[:, joint] = angles
    start = coordinates[0].copy()
    start[joint] += 2 * np.pi  # the reference is one turn up: the log is put on its turn
    result = result_of(robot, coordinates, reference_start=start)
    np.testing.assert_allclose(result.position[:, joint], angles + 2 * np.pi, atol=1e-12)
    assert result.joint_kinds[joint] == "continuous"
    np.testing.assert_allclose(result.position_error[:, joint], angles - angles[0], atol=1e-12)


def test_build_result_has_the_unlocked_joints_and_the_ticks_at_the_limit(scara):
    limit = scara.effort_limit
    tau = np.array([[0.5 * limit[0], -limit[1]], [limit[0], 0.0], [-1.01 * limit[0], 0.999 * limit[1]]])
    result = result_of(scara, np.zeros((3, 2)), tau=tau)
    assert result.joint_names == ("joint1", "joint2") and result.position.shape == (3, 2)  # joints 3-4 locked
    np.testing.assert_array_equal(result.saturated, [[False, True], [True, False], [True, False]])
    np.testing.assert_array_equal(result.effort_limit, limit)


def test_build_result_names_each_joint_that_left_its_limits(load):
    robot = load("panda")
    upper, lower = robot.position_upper, robot.position_lower
    coordinates = np.tile(robot.neutral_coordinates(), (6, 1))
    coordinates[3:5, 3] = upper[3] + np.array([0.02, 0.05])  # ticks 3 and 4 past the upper limit
    coordinates[5, 1] = lower[1] - 0.01
    result = result_of(robot, coordinates)
    violations = {v.joint: v for v in result.joint_limit_violations}
    assert sorted(violations) == sorted([robot.joint_names[1], robot.joint_names[3]])
    assert violations[robot.joint_names[3]].first_time == pytest.approx(3e-3)
    assert violations[robot.joint_names[3]].largest_excursion == pytest.approx(0.05, abs=1e-12)
    assert violations[robot.joint_names[1]].largest_excursion == pytest.approx(0.01, abs=1e-12)


def test_a_file_read_back_finds_its_limit_violations_as_the_run_did(load, tmp_path):
    """The loader assembles through build_result: the violations come from the saved limits."""
    robot = load("panda")
    coordinates = np.tile(robot.neutral_coordinates(), (6, 1))
    coordinates[3:5, 3] = robot.position_upper[3] + np.array([0.02, 0.05])
    tau = np.zeros_like(coordinates)
    tau[2, 0] = robot.effort_limit[0]
    run = result_of(robot, coordinates, tau=tau)
    path = save_npz(run, tmp_path / "panda.npz")
    header = json.loads(str(saved_arrays(path)["header"]))
    header["joint_limit_violations"] = []  # the file's own list is not what the loader trusts
    rewrite(path, header=np.array(json.dumps(header)))
    back = load_result(path)
    assert back.joint_limit_violations == run.joint_limit_violations and len(back.joint_limit_violations) == 1
    np.testing.assert_array_equal(back.saturated, run.saturated)
    np.testing.assert_array_equal(back.position_limits[0], robot.position_lower)
    np.testing.assert_array_equal(back.position_limits[1], robot.position_upper)


def test_a_version_2_file_keeps_the_violations_it_saved(load, tmp_path):
    robot = load("panda")
    coordinates = np.tile(robot.neutral_coordinates(), (4, 1))
    coordinates[2, 1] = robot.position_lower[1] - 0.01
    path = save_npz(result_of(robot, coordinates), tmp_path / "old.npz")
    arrays = saved_arrays(path)
    header = json.loads(str(arrays["header"]))
    header["format_version"] = 2
    kept = {k: v for k, v in arrays.items() if k not in ("position_lower", "position_upper", "header")}
    np.savez(path, header=np.array(json.dumps(header)), **kept)
    back = load_result(path)
    assert back.position_limits is None
    assert [v.joint for v in back.joint_limit_violations] == [robot.joint_names[1]]
