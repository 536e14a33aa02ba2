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


# The paper's appendix, written out here by hand (not read from scara_pin.models.scara).
TABLE_A1 = {  # link: (length l_i [m], centre of mass r_i [m], mass m_i [kg], inertia I_i [kg m^2])
    "link1": (0.25, 0.118, 11.4, 0.23),
    "link2": (0.25, 0.116, 19.5, 0.16),
    "link3": (0.0, 0.0, 2.0, 0.10),
    "link4": (0.0, 0.0, 1.5, 0.10),
}
TABLE_A2 = {  # joint: (max position, min position, max velocity, max torque as printed)
    "joint1": (2.25, -2.25, 3.0, 333.0),
    "joint2": (1.90, -1.90, 3.0, 157.0),
    "joint3": (0.40, 0.14, 0.88, 6.975),
    "joint4": (2.50, -2.50, 20.0, 16.74),
}
TABLE_A3 = {  # motor: (joints, mechanical [s], electrical [s])
    "bls72": (("joint1",), 2.1e-3, 1.1e-3),
    "bls55": (("joint2", "joint3", "joint4"), 1.7e-3, 1.4e-3),
}
ASSUMED_SCREW_LEAD = 0.02  # [m/rev], ours (README): the paper gives no transmission for joint 3


@pytest.mark.parametrize("link", list(TABLE_A1))
def test_inertials_follow_table_a1(parsed, link):
    length, center, mass, inertia_zz = TABLE_A1[link]
    inertial = parsed.link_map[link].inertial
    assert inertial.mass == mass
    assert inertial.origin[:3, 3].tolist() == [center, 0.0, 0.0]
    moments = np.diag(inertial.inertia)
    assert moments[2] == inertia_zz
    ixx, iyy, izz = moments
    assert ixx + iyy > izz and ixx + izz > iyy and iyy + izz > ixx
    index = int(link[-1])
    if index < 4:  # joint i+1 sits at the end of link i: its origin is l_i along x
        assert parsed.joint_map[f"joint{index + 1}"].origin[:3, 3].tolist()[:2] == [length, 0.0]


@pytest.mark.parametrize("joint", list(TABLE_A2))
def test_limits_follow_table_a2(parsed, joint):
    upper, lower, velocity, effort = TABLE_A2[joint]
    limit = parsed.joint_map[joint].limit
    assert (limit.lower, limit.upper, limit.velocity) == (lower, upper, velocity)
    if joint == "joint3":  # printed as a motor torque [N m]: through the assumed screw, a force [N]
        assert limit.effort == pytest.approx(2 * np.pi * effort / ASSUMED_SCREW_LEAD, rel=1e-12)
    else:
        assert limit.effort == effort


@pytest.mark.parametrize("motor", list(TABLE_A3))
def test_motors_follow_table_a3(scara4, motor):
    joints, mechanical, electrical = TABLE_A3[motor]
    for joint in joints:
        assert scara4.motors[joint] == (mechanical, electrical)
        assert scara.JOINT_MOTORS[joint] == motor


def test_actuator_names_are_unique_and_name_their_motor():
    import lxml.etree as etree

    root = etree.fromstring(scara.urdf_string().encode())
    names = [a.get("name") for a in root.iter("actuator")]
    assert len(names) == len(set(names)) == 4
    for transmission in root.iter("transmission"):
        joint = transmission.find("joint").get("name")
        actuator = transmission.find("actuator").get("name")
        motor = next(m for m, (joints, *_) in TABLE_A3.items() if joint in joints)
        assert actuator == f"{joint}_{motor}"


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
