"""Scenario files: the shipped examples run, every inconsistency is a clear error at load or build."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from scara_pin import InvalidGain, InvalidReference, InvalidScenario, UnknownJoint
from scara_pin.metrics import tracking_metrics
from scara_pin.plant import REALISTIC_SCARA
from scara_pin.scenario import Scenario, load_scenario, scenario_from_dict, shipped_scenarios


def test_three_example_scenarios_ship():
    assert {"paper", "ur5_waypoints", "panda_default"} <= set(shipped_scenarios())


@pytest.mark.parametrize("name", shipped_scenarios())
def test_shipped_scenarios_run_and_track(name):
    result = load_scenario(name).build().run()
    metrics = tracking_metrics(result)
    assert metrics.max_abs_position_error.max() < 0.05
    assert np.all(metrics.max_abs_torque < result.effort_limit)


def test_paper_file_is_the_default_case():
    from_file = load_scenario("paper").build().run()
    default = Scenario().build().run()
    np.testing.assert_array_equal(from_file.q, default.q)


def test_waypoints_are_visited(tmp_path):
    scenario = load_scenario("ur5_waypoints")
    robot = scenario.load_robot()
    trajectory = scenario.trajectory(robot)
    first = trajectory.segments[0]
    np.testing.assert_allclose(trajectory.sample(first.duration).q, scenario.reference.waypoints[0])


def write(tmp_path, text):
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


def test_relative_urdf_path_is_taken_from_the_file(tmp_path):
    from scara_pin.models import scara

    (tmp_path / "arm.urdf").write_text(scara.urdf_string())
    scenario = load_scenario(write(tmp_path, 'robot = "arm.urdf"\nlocked_joints = ["joint3", "joint4"]\nhold = 0.1\n'))
    assert scenario.robot == str(tmp_path / "arm.urdf")
    assert scenario.load_robot().joint_names == ("joint1", "joint2")


@pytest.mark.parametrize(
    "text, error, match",
    [
        ("robot = 'scara'\ncontroler = 'vs'\n", InvalidScenario, r"unknown keys \['controler'\]"),
        ("[reference]\ngoall = [1, 1]\n", InvalidScenario, r"unknown keys \['goall'\] in \[reference\]"),
        ("controller = 'smc'\n", InvalidScenario, "unknown controller 'smc'; known: vs, vs-implicit, vs-eq"),
        ("controller = 'pd'\n[gains]\nk1 = 3.0\n", InvalidScenario, r"gains \['k1'\] do not apply to controller 'pd'"),
        ("robot = 5\n", InvalidScenario, "robot must be a non-empty string, got 5"),
        ("hold = -1\n", InvalidScenario, "hold must be a finite number >= 0"),
        ("robot = 'scara'\n[reference\n", InvalidScenario, "not valid TOML"),
        ("control_period = '1 ms'\n", InvalidScenario, r"control_period must be a finite number > 0 \[s\], got '1 ms'"),
        ("control_period = { value = 1 }\n", InvalidScenario, "control_period must be a finite number > 0"),
        ("mass_scale = true\n", InvalidScenario, "mass_scale must be a finite number > 0, got True"),
        ("duration = nan\n", InvalidScenario, "duration must be a finite number > 0"),
        ("plant_substeps = 2.5\n", InvalidScenario, "plant_substeps must be an integer >= 1, got 2.5"),
        ("plant_substeps = true\n", InvalidScenario, "plant_substeps must be an integer >= 1"),
        ("integrator = 4\n", InvalidScenario, "unknown integrator 4"),
        ("[gains]\ngravity_compensation = 1\n", InvalidScenario, "gains.gravity_compensation must be true or false"),
        ("[gains]\nk1 = '10'\n", InvalidScenario, "gains.k1 must be a number or a list of numbers"),
        ("[gains]\nk1 = [10, 'x']\n", InvalidScenario, "gains.k1 must hold numbers only"),
        ("[gains]\nk1 = true\n", InvalidScenario, "gains.k1 must be a number or a list of numbers, got True"),
        ("locked_joints = 'joint3'\n", InvalidScenario, "locked_joints must be a table"),
        ("locked_joints = { joint3 = 'up' }\n", InvalidScenario, "locked_joints.joint3 must be a finite number"),
        ("[reference]\nstart = 0.0\n", InvalidScenario, "reference.start must be a list of numbers, got 0.0"),
        ("[reference]\ngoal = [1.0, '2']\n", InvalidScenario, "reference.goal must hold numbers only"),
        ("[reference]\nmax_velocity = { a = 1 }\n", InvalidScenario, "reference.max_velocity must be a number"),
        ("[reference]\nwaypoints = [[1.0, 1.0], 2.0]\n", InvalidScenario, r"reference.waypoints\[1\] must be a list"),
        ("[reference]\nkind = 3\n", InvalidScenario, "unknown reference.kind 3"),
        ("reference = 3\n", InvalidScenario, r"\[reference\] must be a table"),
        ("gains = [1]\n", InvalidScenario, "gains must be a table"),
        ("tool_frame = 3\n", InvalidScenario, "tool_frame must be a non-empty string, got 3"),
        ("tool_frame = ''\n", InvalidScenario, "tool_frame must be a non-empty string"),
    ],
)
def test_bad_files_fail_at_load(tmp_path, text, error, match):
    path = write(tmp_path, text)
    with pytest.raises(error, match=match) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.count(str(path)) == 1 and "\n" not in message


def test_a_folder_or_non_utf8_file_is_not_a_scenario(tmp_path):
    with pytest.raises(InvalidScenario, match="is a folder, not a TOML file"):
        load_scenario(tmp_path)
    path = tmp_path / "latin.toml"
    path.write_bytes("robot = 'bras'\n# é\n".encode("latin-1"))
    with pytest.raises(InvalidScenario, match="not UTF-8 text"):
        load_scenario(path)


def test_numpy_numbers_are_numbers():
    scenario = Scenario(control_period=np.float32(0.002), mass_scale=np.int64(2), hold=np.float64(0.1))
    assert scenario.control_period == pytest.approx(0.002)


@pytest.mark.parametrize(
    "changes, error, match",
    [
        ({"gains": {"k1": [10.0, 10.0, 10.0]}}, InvalidGain, "gain k1 must be a scalar or have 2 entries"),
        ({"robot": "scara-4dof", "locked_joints": {"wrist": 0.0}}, UnknownJoint, "cannot lock unknown joint 'wrist'"),
        ({"reference": {"goal": [2.0, 2.5]}}, InvalidReference, r"goal outside the joint limits: joint2=2.5"),
        ({"reference": {"goal": [2.0]}}, InvalidReference, "start and goal must be 1-D of equal size"),
        ({"reference": {"start": [0.0], "goal": [1.0]}}, InvalidReference, "scara has 2 joints; start and goal have 1"),
        ({"robot": "ur5", "reference": {"start": [0.0] * 6, "goal": [0.0] * 5}}, InvalidReference, "equal size"),
    ],
)
def test_inconsistent_scenarios_fail_at_build(changes, error, match):
    scenario = scenario_from_dict({"hold": 0.1, **changes})
    with pytest.raises(error, match=match):
        scenario.build()


def test_scenario_round_trips_through_plain_data():
    scenario = Scenario(robot="ur5", controller="pid", gains={"kp": 50.0}, mass_scale=1.1, hold=0.2)
    again = scenario_from_dict(scenario.as_dict())
    assert dataclasses.asdict(again) == dataclasses.asdict(scenario)


def test_plant_table_reads_presets_and_changes(tmp_path):
    path = write(tmp_path, "[plant]\npreset = 'realistic'\ndelay_ticks = 0\nfriction = { coulomb = [2.0, 1.0] }\n")
    scenario = load_scenario(path)
    spec = scenario.plant_spec(scenario.load_robot())
    assert spec.delay_ticks == 0 and spec.friction["coulomb"] == (2.0, 1.0)
    assert spec.actuator_lag == (1.1e-3, 1.4e-3)  # the rest of the preset stays
    assert spec.friction["static"] == REALISTIC_SCARA.friction["static"]  # and the rest of its friction table
    simulation = scenario.build()
    assert simulation.effects.friction is not None and simulation.effects.delay_line is None
    assert simulation.metadata["plant"]["encoder_counts"] == 400000


def test_mass_scale_multiplies_the_plant_presets():
    scenario = Scenario(mass_scale=1.2, plant={"preset": "realistic"})
    assert scenario.plant_spec(scenario.load_robot()).mass_scale == pytest.approx(1.1 * 1.2)


@pytest.mark.parametrize(
    "text, match",
    [
        ("[plant]\npreset = 'lab'\n", r"\[plant\] preset must be one of ideal, realistic; got 'lab'"),
        ("[plant]\ndelay_ticks = -1\n", r"\[plant\] delay_ticks must be a whole number >= 0"),
        ("[plant]\nlag = 1e-3\n", r"unknown keys \['lag'\] in \[plant\]"),
        ("plant = 3\n", "plant must be a table"),
    ],
)
def test_bad_plant_tables_name_the_file_and_key(tmp_path, text, match):
    path = write(tmp_path, text)
    with pytest.raises(InvalidScenario, match=match) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_the_shipped_tuned_scenario_runs_on_its_plant():
    scenario = load_scenario("vs_tuned_realistic")
    assert scenario.plant == {"preset": "realistic"} and scenario.controller == "vs"
    metrics = tracking_metrics(scenario.build().run())
    assert np.all(metrics.max_abs_position_error < 1e-2)  # measured 5.9e-3 / 8.2e-3 rad
    assert np.all(metrics.torque_total_variation < 2000.0)  # measured 754 / 263; the start's (25): ~2e4


def test_an_unknown_tool_frame_is_refused_at_build():
    from scara_pin import UnknownFrame

    with pytest.raises(UnknownFrame, match=r"unknown frame 'tool0'; frames of scara are \['base_link'"):
        Scenario(tool_frame="tool0").build()


# One value per PlantSpec field, each unlike the realistic preset's (a new field must get one here).
PRESET_OVERRIDES = {
    "mass_scale": 1.3,
    "link_mass_scales": [1.1, 1.0, 0.9, 1.2],
    "link_inertia_scales": [0.9, 1.2, 1.1, 1.0],
    "payload": {"mass": 2.0, "center": [0.0, 0.0, 0.05]},
    "armature": [0.5, 0.2],
    "friction": {"coulomb": [5.0, 2.0]},
    "actuator_lag": [2e-3, 3e-3],
    "encoder_counts": 4096,
    "sensor_noise": 2e-5,
    "velocity_cutoff": 50.0,
    "delay_ticks": 2,
    "seed": 7,
    "velocity_estimator": "levant",
}


def test_every_plant_field_has_an_override_case():
    assert set(PRESET_OVERRIDES) == {field.name for field in dataclasses.fields(REALISTIC_SCARA)}


@pytest.mark.parametrize("field", sorted(PRESET_OVERRIDES))
def test_a_plant_field_changes_the_preset_and_nothing_else(field):
    """Issue 18: `preset = "realistic"` with any one field changed is that preset with that field changed."""
    value = PRESET_OVERRIDES[field]
    scenario = scenario_from_dict({"hold": 0.1, "plant": {"preset": "realistic", field: value}})
    robot = scenario.load_robot()
    spec = scenario.plant_spec(robot)
    preset = dataclasses.asdict(REALISTIC_SCARA)
    got = dataclasses.asdict(spec)
    for name in preset:
        if name != field:
            assert got[name] == preset[name], name
    if field == "friction":  # a table changes the preset's table key by key
        assert spec.friction["coulomb"] == (5.0, 2.0) and spec.friction["static"] == preset["friction"]["static"]
    elif isinstance(value, list):
        assert got[field] == tuple(value)
    elif isinstance(value, dict):
        assert dict(got[field]) == {k: tuple(v) if isinstance(v, list) else v for k, v in value.items()}
    else:
        assert got[field] == value
    assert got[field] != preset[field]
    plant = spec.build(robot)  # and the plant builds
    assert plant.encoder is not None and plant.actuator is not None


@pytest.mark.parametrize(
    "plant, match",
    [
        ({"friction": {"coupled": "no"}}, r"\[plant\] friction.coupled must be true or false, got 'no'"),
        ({"armature": True}, r"\[plant\] armature must be a number or a list of numbers >= 0"),
        ({"friction": 5}, r"\[plant\] friction must be a table of .* or \"urdf\", got 5"),
        ({"link_mass_scales": ["a", 1.0]}, r"\[plant\] link_mass_scales must be a list of numbers > 0"),
        ({"link_inertia_scales": {"a": 1}}, r"\[plant\] link_inertia_scales must be a list of numbers > 0"),
        ({"payload": {"mass": 1.0, "center": "tool"}}, r"\[plant\] payload.center must be a list of 3 numbers"),
        ({"payload": {"mass": "1"}}, r"\[plant\] payload.mass must be a finite number >= 0"),
        ({"payload": {"mass": 1.0, "inertia": [1.0, 1.0, -1.0]}}, r"payload.inertia must be 3 finite and >= 0"),
        ({"actuator_lag": float("nan")}, r"\[plant\] actuator_lag must be .* each finite"),
        ({"encoder_counts": [4096, "x"]}, r"\[plant\] encoder_counts must be a number or a list of numbers >= 1"),
        ({"seed": -1}, r"\[plant\] seed must be a whole number >= 0, got -1"),
        ({"delay_ticks": 1.5}, r"\[plant\] delay_ticks must be a whole number >= 0"),
        ({"velocity_cutoff": [100.0]}, r"\[plant\] velocity_cutoff must be a finite number > 0 \[Hz\]"),
        ({"preset": ["realistic"]}, r"\[plant\] preset must be one of ideal, realistic"),
        ({"friction": {"viscous": True}}, r"\[plant\] friction.viscous must be a number or a list"),
    ],
)
def test_hostile_plant_tables_are_one_line_naming_file_and_key(tmp_path, plant, match):
    with pytest.raises(InvalidScenario, match=match) as info:
        scenario_from_dict({"plant": plant}, origin="lab.toml")
    message = str(info.value)
    assert message.startswith("lab.toml: ") and "\n" not in message


@pytest.mark.parametrize("field", ["sensor_noise", "velocity_cutoff"])
def test_noise_and_cutoff_need_an_encoder_on_the_ideal_plant_named_with_the_file(field):
    with pytest.raises(InvalidScenario, match=rf"^lab.toml: \[plant\] {field} needs encoder_counts"):
        scenario_from_dict({"plant": {field: 1e-3}}, origin="lab.toml")
    scenario_from_dict({"plant": {field: 1e-3, "encoder_counts": 4096}})
    scenario_from_dict({"plant": {field: 1e-3, "preset": "realistic"}})


@pytest.mark.parametrize("robot", ["scara", "ur5", "panda", "scara-4dof"])
def test_preset_fields_are_the_fields_the_presets_set(robot):
    from scara_pin.plant import PLANT_PRESETS, PRESET_FIELDS, PlantSpec, plant_preset

    model = Scenario(robot=robot).load_robot()
    for name in PLANT_PRESETS:
        spec = plant_preset(name, model)
        changed = {
            f.name for f in dataclasses.fields(PlantSpec) if getattr(spec, f.name) != getattr(PlantSpec(), f.name)
        }
        assert changed == PRESET_FIELDS[name], name


# ------------------------------------------------------------------------ an identified model
def identified_scara(scara):
    """A SCARA model that is not the URDF's: a load, rotor inertia and friction, per joint different."""
    from scara_pin.robot import Friction

    friction = Friction(np.array([6.5, 3.1]), np.array([9.9, 4.7]), np.array([0.8, -0.35]))
    return scara.with_payload(3.0, (0.02, -0.01, 0.0)).with_armature([0.07, 0.045]).with_friction(friction)


def write_model(robot, path):
    from scara_pin.identification import ArmModel, save_model

    return save_model(ArmModel.of_robot(robot), path)


def test_a_scenario_model_is_the_controllers_while_the_plant_stays_the_urdfs(tmp_path, scara):
    model = identified_scara(scara)
    path = write_model(model, tmp_path / "model.toml")
    scenario = Scenario(controller="ct", model=str(path), plant={"preset": "realistic", "delay_ticks": 0})
    simulation = scenario.build()
    q = np.array([0.3, -0.8])
    np.testing.assert_allclose(simulation.controller.robot.mass_matrix(q), model.mass_matrix(q), rtol=1e-12)
    for believed, identified in zip(simulation.controller.robot.friction, model.friction, strict=True):
        np.testing.assert_array_equal(believed, identified)
    # The plant is the URDF's arm with the [plant] effects (the realistic preset's friction), not the model.
    urdf_plant = scenario.plant_spec(scara).rigid_body(scara)
    np.testing.assert_allclose(simulation.plant.mass_matrix(q), urdf_plant.mass_matrix(q), rtol=1e-12)
    assert not np.allclose(urdf_plant.mass_matrix(q), model.mass_matrix(q), rtol=1e-3)
    np.testing.assert_array_equal(simulation.effects.friction.coulomb, REALISTIC_SCARA.friction["coulomb"])
    assert simulation.metadata["scenario"]["model"] == str(path)
    # The loop's braking model (position guard and safe state) plans with the controller's model too.
    braking = scenario.build_loop().braking.robot
    np.testing.assert_allclose(braking.mass_matrix(q), model.mass_matrix(q), rtol=1e-12)


def test_default_gains_follow_the_identified_model(tmp_path, scara):
    from scara_pin.tuning import default_gains

    model = identified_scara(scara)
    scenario = Scenario(controller="vs-eq", model=str(write_model(model, tmp_path / "model.toml")))
    controller = scenario.build().controller
    reference = scenario.trajectory(scenario.controller_robot())
    expected = default_gains("vs-eq", model, reference, scenario.control_period, scenario.model_error)
    np.testing.assert_allclose(controller.switching_gain, expected["switching_gain"])
    nominal = Scenario(controller="vs-eq").build().controller
    assert np.all(controller.switching_gain > nominal.switching_gain)  # the heavier believed arm needs more


def test_a_scenario_file_takes_its_model_path_relative_to_itself(tmp_path, scara):
    folder = tmp_path / "cell"
    folder.mkdir()
    write_model(identified_scara(scara), folder / "arm.toml")
    (folder / "run.toml").write_text('controller = "ct"\nmodel = "arm.toml"\n')
    scenario = load_scenario(folder / "run.toml")
    assert scenario.model == str((folder / "arm.toml").resolve())
    np.testing.assert_allclose(scenario.controller_robot().armature, [0.07, 0.045])


def test_a_model_for_another_arm_is_refused_at_build(tmp_path, load):
    from scara_pin.errors import InvalidModelFile

    path = write_model(load("ur5"), tmp_path / "ur5.toml")
    with pytest.raises(InvalidModelFile, match=r"for joints \['shoulder_pan_joint'"):
        Scenario(model=str(path)).build()
