"""The generated SCARA URDF against Tables A1-A2 and the checked-in file."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from scara_pin.models import scara


def test_checked_in_urdf_is_what_the_code_generates():
    path = Path(__file__).resolve().parents[1] / "urdf" / "scara.urdf"
    assert path.read_text(encoding="utf-8") == scara.urdf_string(), (
        "urdf/scara.urdf is stale: run `python -m scara_pin.models.scara`"
    )


@pytest.fixture(scope="module")
def parsed():
    return yourdfpy.URDF.load(io.BytesIO(scara.urdf_string().encode()), build_scene_graph=False, load_meshes=False)


def test_urdf_validates(parsed):
    assert parsed.validate()


@pytest.mark.parametrize("index, link", list(enumerate(scara.LINKS)))
def test_inertials_follow_table_a1(parsed, index, link):
    inertial = parsed.link_map[f"link{index + 1}"].inertial
    assert inertial.mass == pytest.approx(link.mass)
    assert inertial.origin[:3, 3] == pytest.approx([link.center_of_mass, 0.0, 0.0])
    moments = np.diag(inertial.inertia)
    assert moments[2] == pytest.approx(link.inertia_zz)
    ixx, iyy, izz = moments
    assert ixx + iyy > izz and ixx + izz > iyy and iyy + izz > ixx


@pytest.mark.parametrize("index, name", list(enumerate(scara.JOINT_NAMES)))
def test_limits_follow_table_a2(parsed, index, name):
    limit = parsed.joint_map[name].limit
    expected = scara.LIMITS[index]
    assert (limit.lower, limit.upper, limit.velocity) == pytest.approx(expected[:3])
    assert limit.effort == pytest.approx(expected.effort)


def test_quill_force_limit_is_motor_torque_through_the_screw():
    assert scara.LIMITS[2].effort == pytest.approx(2 * np.pi * 6.975 / 0.02)


def test_kinematic_layout(parsed):
    joints = parsed.joint_map
    assert [joints[n].type for n in scara.JOINT_NAMES] == ["revolute", "revolute", "prismatic", "revolute"]
    assert joints["joint2"].origin[:3, 3] == pytest.approx([0.25, 0, 0])
    assert joints["joint3"].origin[:3, 3] == pytest.approx([0.25, 0, 0])
    for name in scara.JOINT_NAMES:
        assert abs(joints[name].axis[2]) == pytest.approx(1.0)


def test_every_link_has_visual_geometry(parsed):
    for link in parsed.robot.links:
        assert link.visuals, link.name


def test_transmissions_name_table_a3_motors():
    text = scara.urdf_string()
    for joint, motor in scara.JOINT_MOTORS.items():
        assert f'<joint name="{joint}">' in text
        assert motor in scara.MOTORS
    assert scara.MOTORS["bls72"].mechanical == pytest.approx(2.1e-3)
    assert scara.MOTORS["bls55"].electrical == pytest.approx(1.4e-3)
