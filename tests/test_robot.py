"""Robot loading and dynamics against independent truth (Tables A1-A2 by hand, energy, FD)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import scara_pin
from scara_pin import catalog

from .conftest import random_state

ARMS = ["scara", "scara-4dof", "ur5", "panda", "kinova", "z1", "xarm7"]


def planar_two_link(q, v):
    """H(q) and C(q, v) v of links 1-2 with links 3+4 as a point load with inertia at the tip."""
    # Table A1, written out (not read from the code that generated the URDF).
    (l1, r1, m1, i1), (l2, r2, m2, i2) = (0.25, 0.118, 11.4, 0.23), (0.25, 0.116, 19.5, 0.16)
    load_mass, load_inertia = 2.0 + 1.5, 0.10 + 0.10
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    h22 = i2 + m2 * r2**2 + load_inertia + load_mass * l2**2
    h12 = h22 + (m2 * r2 + load_mass * l2) * l1 * c2
    h11 = i1 + m1 * r1**2 + (m2 + load_mass) * l1**2 + h22 + 2 * (m2 * r2 + load_mass * l2) * l1 * c2
    h = (m2 * r2 + load_mass * l2) * l1 * s2
    coriolis = np.array([-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2])
    return np.array([[h11, h12], [h12, h22]]), coriolis


@pytest.mark.parametrize(
    "q, v",
    [([0.0, 0.0], [0.0, 0.0]), ([0.3, -1.2], [1.0, -2.0]), ([2.0, 1.5], [-3.0, 3.0]), ([-2.2, 1.9], [0.4, 0.1])],
)
def test_two_dof_scara_matches_hand_derived_model(scara, q, v):
    inertia, coriolis = planar_two_link(np.array(q), np.array(v))
    np.testing.assert_allclose(scara.mass_matrix(q), inertia, rtol=0, atol=1e-9)
    np.testing.assert_allclose(scara.bias(q, v), coriolis, rtol=0, atol=1e-9)
    np.testing.assert_allclose(scara.coriolis_matrix(q, v) @ np.array(v), coriolis, atol=1e-9)
    np.testing.assert_allclose(scara.gravity(q), 0.0, atol=1e-12)


def test_two_dof_scara_locks_joints_3_and_4_at_documented_values(scara):
    assert scara.joint_names == ("joint1", "joint2")
    assert scara.locked_joints == catalog.SCARA_2DOF_LOCK
    np.testing.assert_allclose(scara.effort_limit, [333.0, 157.0])
    np.testing.assert_allclose(scara.position_upper, [2.25, 1.90])
    np.testing.assert_allclose(scara.velocity_limit, [3.0, 3.0])


def test_four_dof_gravity_on_quill_is_carried_weight(scara4):
    carried = 2.0 + 1.5  # Table A1: links 3 and 4
    gravity = scara4.gravity([0.4, -0.7, 0.2, 1.0])
    # The quill's axis points down (-z): holding it up takes a negative force.
    np.testing.assert_allclose(gravity, [0.0, 0.0, -carried * 9.81, 0.0], atol=1e-9)


@pytest.mark.parametrize("name", ARMS)
def test_mass_matrix_is_symmetric_positive_definite(load, rng, name):
    robot = load(name)
    for _ in range(10):
        q, _ = random_state(robot, rng)
        inertia = robot.mass_matrix(q)
        np.testing.assert_array_equal(inertia, inertia.T)
        assert np.linalg.eigvalsh(inertia).min() > 0


@pytest.mark.parametrize("name", ARMS)
def test_aba_agrees_with_crba_and_rnea(load, rng, name):
    robot = load(name)
    q, v = random_state(robot, rng)
    tau = rng.uniform(-1, 1, robot.nv) * robot.effort_limit * 0.1
    a = robot.forward_dynamics(q, v, tau)
    np.testing.assert_allclose(robot.mass_matrix(q) @ a + robot.bias(q, v), tau, atol=1e-8)
    np.testing.assert_allclose(robot.inverse_dynamics(q, v, a), tau, atol=1e-8)


@pytest.mark.parametrize("name", ARMS)
def test_mass_matrix_matches_finite_difference_of_inverse_dynamics(load, rng, name):
    robot = load(name)
    q, _ = random_state(robot, rng)
    zero = np.zeros(robot.nv)
    step = 1e-3
    columns = [
        (robot.inverse_dynamics(q, zero, step * e) - robot.inverse_dynamics(q, zero, -step * e)) / (2 * step)
        for e in np.eye(robot.nv)
    ]
    np.testing.assert_allclose(np.array(columns).T, robot.mass_matrix(q), atol=1e-7)


@pytest.mark.parametrize("name", ["scara", "scara-4dof", "panda", "kinova"])
def test_unforced_plant_conserves_energy(load, rng, name):
    robot = load(name)
    q, v = random_state(robot, rng, speed=0.5)
    zero = np.zeros(robot.nv)

    def energy(q, v):
        return robot.kinetic_energy(q, v) + robot.potential_energy(q)

    def deriv(q, v):
        return v, robot.forward_dynamics(q, v, zero)

    e0, dt = energy(q, v), 1e-3
    for _ in range(300):  # classical RK4 on the manifold, 0.3 s
        k1q, k1v = deriv(q, v)
        k2q, k2v = deriv(robot.integrate(q, k1q, dt / 2), v + dt / 2 * k1v)
        k3q, k3v = deriv(robot.integrate(q, k2q, dt / 2), v + dt / 2 * k2v)
        k4q, k4v = deriv(robot.integrate(q, k3q, dt), v + dt * k3v)
        q = robot.integrate(q, (k1q + 2 * k2q + 2 * k3q + k4q) / 6, dt)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    scale = max(abs(e0), robot.kinetic_energy(*random_state(robot, rng, speed=0.5)), 1.0)
    assert abs(energy(q, v) - e0) < 1e-6 * scale


def test_continuous_joints_round_trip_and_wrap(load):
    robot = load("kinova")
    assert robot.nq == 9 and robot.nv == 6
    kinds = [k.value for k in robot.joint_kinds]
    assert kinds.count("continuous") == 3
    coords = np.array([3.0, 1.0, 2.0, -3.0, 1.5, 0.5])
    q = robot.configuration(coords)
    np.testing.assert_allclose(robot.coordinates(q), coords, atol=1e-12)
    desired = coords.copy()
    desired[0] = -3.0  # 3.0 and -3.0 are 2 pi - 6 = 0.283 rad apart the short way
    error = robot.position_error(q, desired)
    assert error[0] == pytest.approx(6.0 - 2 * np.pi)
    np.testing.assert_allclose(error[1:], 0.0, atol=1e-12)


def test_mass_scale_scales_the_plant_only(scara):
    heavy = scara.with_mass_scale(1.5)
    q = [0.2, 0.9]
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.5 * scara.mass_matrix(q), rtol=1e-12)
    assert scara.mass_matrix(q)[0, 0] == pytest.approx(planar_two_link(np.array(q), np.zeros(2))[0][0, 0])


def test_geometry_models_load_with_package_meshes(load):
    robot = load("ur5")
    assert robot.visual_model.ngeoms > 0
    assert all(g.meshPath == "" or not g.meshPath.startswith("package://") for g in robot.visual_model.geometryObjects)


def test_completeness_reports_massless_links_and_missing_limits(tmp_path):
    urdf = tmp_path / "incomplete.urdf"
    urdf.write_text(
        """<robot name="incomplete">
          <link name="base"/>
          <link name="arm"><inertial><mass value="1"/>
            <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
          <link name="tip"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
          <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
            <limit lower="-1" upper="1" effort="0" velocity="0"/></joint>
          <joint name="tool" type="fixed"><parent link="arm"/><child link="tip"/></joint>
        </robot>"""
    )
    robot = scara_pin.load_robot(urdf)
    problems = {(p.item, p.blocking) for p in robot.completeness()}
    assert ("shoulder", True) in problems and ("tip", False) in problems
    with pytest.raises(scara_pin.IncompleteModel, match="shoulder: effort limit is 0; it must be finite and > 0"):
        robot.check_complete()
    assert robot.warnings() == ["tip: link has geometry but no inertial (carried as massless)"]


# ---------------------------------------------------------------------------- bad input
def test_unknown_robot_lists_known_names():
    with pytest.raises(scara_pin.RobotNotFound, match=r"unknown robot 'pandaa'.*known: scara, scara-4dof"):
        scara_pin.load_robot("pandaa")
    assert issubclass(scara_pin.RobotNotFound, LookupError)


def test_unknown_joint_to_lock_lists_joints():
    with pytest.raises(scara_pin.UnknownJoint, match=r"'elbow'.*joints are \['joint1', 'joint2'"):
        scara_pin.load_robot("scara-4dof", locked_joints=["elbow"])


def test_lock_value_outside_limits_is_rejected():
    with pytest.raises(scara_pin.InvalidArgument, match=r"joint3.*outside its limits"):
        scara_pin.load_robot("scara-4dof", locked_joints={"joint3": 1.0})


def test_missing_file(tmp_path):
    with pytest.raises(scara_pin.RobotNotFound, match="not a URDF file"):
        scara_pin.load_robot(tmp_path / "nothing.urdf")


@pytest.mark.parametrize(
    "text, match",
    [
        ("<robot name='x'><link name='a'>", "malformed XML"),
        ("<notarobot/>", "expected <robot>"),
        ("<robot name='x'><link name='a'/></robot>", "no movable joint"),
    ],
)
def test_bad_urdf(tmp_path, text, match):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(scara_pin.InvalidURDF, match=match):
        scara_pin.load_robot(path)
    assert issubclass(scara_pin.InvalidURDF, ValueError)


def test_external_entities_are_never_expanded(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET")
    path = tmp_path / "xxe.urdf"
    path.write_text(
        f"""<?xml version="1.0"?>
        <!DOCTYPE robot [<!ENTITY leak SYSTEM "file://{secret}">]>
        <robot name="x"><link name="a"/><link name="b"><inertial><mass value="1"/>
        <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="&leak;" type="revolute"><parent link="a"/><child link="b"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""
    )
    with pytest.raises(scara_pin.InvalidURDF, match="entity declarations are not allowed") as info:
        scara_pin.load_robot(path)
    assert "TOP-SECRET" not in str(info.value)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda r: r.mass_matrix([0.0]), r"q must have shape \(2,\)"),
        (lambda r: r.bias([0.0, 0.0], [np.nan, 0.0]), "v must be finite"),
        (lambda r: r.forward_dynamics([0, 0], [0, 0], [1, 2, 3]), r"tau must have shape"),
        (lambda r: r.inverse_dynamics([0, np.inf], [0, 0], [0, 0]), "q must be finite"),
        (lambda r: r.with_mass_scale(0.0), "mass scale must be a finite number > 0"),
    ],
)
def test_dynamics_reject_bad_shapes_and_values(scara, call, match):
    with pytest.raises(scara_pin.InvalidArgument, match=match):
        call(scara)


# -------------------------------------------------------------- URDF problems, one line each
def urdf_text(
    joint="",
    links="",
    extra_joint="",
    inertial=None,
    limit='<limit lower="-1" upper="1" effort="5" velocity="2"/>',
    kind="revolute",
    child="arm",
):
    inertial = inertial or (
        '<inertial><origin xyz="0.3 0 0"/><mass value="2"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    return (
        f'<robot name="r"><link name="base"/><link name="arm">{inertial}</link>{links}'
        f'<joint name="shoulder" type="{kind}"><parent link="base"/><child link="{child}"/><axis xyz="0 0 1"/>'
        f"{limit}</joint>{joint}{extra_joint}</robot>"
    )


@pytest.mark.parametrize(
    "text, match",
    [
        ("<robot name='x'><link name='a'>", "malformed XML"),
        ("<notarobot/>", "expected <robot>"),
        ("<robot name='x'/>", "no <link> element"),
        ("<robot name='x'><link name='a'/></robot>", "no movable joint"),
        (urdf_text(child="nope"), "joint 'shoulder' names child link 'nope', which does not exist"),
        (urdf_text(links='<link name="arm"/>'), "two links are named 'arm'; link names must be unique"),
        (
            urdf_text(joint='<joint name="shoulder" type="fixed"><parent link="arm"/><child link="base"/></joint>'),
            "two joints are named 'shoulder'",
        ),
        (
            urdf_text(inertial='<inertial><mass value="nan"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'),
            r"link 'arm': <inertial/mass value=\"nan\"> must be a finite number",
        ),
        (
            urdf_text(inertial='<inertial><mass value="1e999"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'),
            r"link 'arm': <inertial/mass value=\"1e999\"> must be a finite number",
        ),
        (urdf_text(limit='<limit lower="-1" upper="x" effort="5" velocity="2"/>'), r"joint 'shoulder': <limit upper"),
        (
            urdf_text().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1"/>'),
            r"joint 'shoulder': <axis xyz=\"0 1\"> must be 3 finite numbers",
        ),
        (urdf_text(kind="hinge"), "joint 'shoulder' has type 'hinge'"),
        (
            urdf_text(links='<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="/etc/passwd"/>'),
            "XInclude is not supported",
        ),
    ],
)
def test_broken_urdfs_are_one_line_naming_the_item(tmp_path, text, match):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(scara_pin.InvalidURDF, match=match) as info:
        scara_pin.load_robot(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


@pytest.mark.parametrize(
    "limit, findings",
    [
        (
            "",
            [
                "no <limit> element (effort missing)",
                "no <limit> element (velocity missing)",
                "no <limit> element (position missing)",
            ],
        ),
        ('<limit lower="-1" upper="1" velocity="2"/>', ["<limit> has no effort attribute"]),
        ('<limit lower="-1" upper="1" effort="5"/>', ["<limit> has no velocity attribute"]),
        ('<limit lower="-1" upper="1" effort="0" velocity="2"/>', ["effort limit is 0; it must be finite and > 0"]),
        ('<limit effort="5" velocity="2"/>', ["position limits [0, 0]: lower must be < upper"]),
    ],
)
def test_missing_limits_are_named_by_the_completeness_check(tmp_path, limit, findings):
    path = tmp_path / "arm.urdf"
    path.write_text(urdf_text(limit=limit))
    robot = scara_pin.load_robot(path)  # loads: the parser never sees what is missing
    assert [p.message for p in robot.completeness() if p.item == "shoulder"] == findings
    with pytest.raises(scara_pin.IncompleteModel, match=re.escape("shoulder: " + findings[0])):
        robot.check_complete()


def test_only_a_massless_moving_subtree_blocks_the_dynamics(tmp_path):
    massless_middle = urdf_text(
        inertial=" ",
        links='<link name="hand"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>',
        joint='<joint name="wrist" type="fixed"><parent link="arm"/><child link="hand"/></joint>',
    )
    path = tmp_path / "middle.urdf"
    path.write_text(massless_middle)
    robot = scara_pin.load_robot(path)  # arm has no mass, but the hand it carries has
    assert [p for p in robot.completeness() if p.requirement is scara_pin.Requirement.DYNAMICS] == []
    path.write_text(urdf_text(inertial=" "))
    robot = scara_pin.load_robot(path)
    dynamics = [p for p in robot.completeness() if p.requirement is scara_pin.Requirement.DYNAMICS]
    assert [(p.item, "link 'arm' and below" in p.message) for p in dynamics] == [("shoulder", True)]
    with pytest.raises(scara_pin.IncompleteModel, match="singular"):
        robot.check_complete([scara_pin.Requirement.DYNAMICS])


def test_a_small_triangle_inequality_breach_is_a_warning(tmp_path):
    path = tmp_path / "odd.urdf"
    inertia = 'ixx="0.045" iyy="0.045" izz="0.1" ixy="0" ixz="0" iyz="0"'  # 10 % short: as published files are
    path.write_text(
        urdf_text(inertial=f'<inertial><origin xyz="0.3 0 0"/><mass value="2"/><inertia {inertia}/></inertial>')
    )
    robot = scara_pin.load_robot(path)
    assert any("break the triangle inequality" in w and w.startswith("arm: ") for w in robot.warnings())


@pytest.mark.parametrize("izz", ["0.1", "1e3"])
def test_an_inertia_no_body_has_is_refused_at_load_naming_the_link(tmp_path, izz):
    # It loaded and ran with a warning: I1 + I2 = 0.02 against I3 = 0.1 is 80 % short.
    path = tmp_path / "odd.urdf"
    inertia = f'ixx="0.01" iyy="0.01" izz="{izz}" ixy="0" ixz="0" iyz="0"'
    path.write_text(
        urdf_text(inertial=f'<inertial><origin xyz="0.3 0 0"/><mass value="2"/><inertia {inertia}/></inertial>')
    )
    with pytest.raises(scara_pin.InvalidURDF, match=r"link 'arm': principal moments .* break the triangle inequality"):
        scara_pin.load_robot(path)


@pytest.mark.parametrize(
    "inertia, mass, refusal",
    [
        ('ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"', "-2", "link 'arm' has a negative mass -2 kg"),
        ('ixx="-0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"', "2", "link 'arm': rotational inertia is not"),
        # positive diagonal, but the off-diagonal term makes a moment negative: 0.1 - 0.2 < 0
        ('ixx="0.1" iyy="0.1" izz="0.1" ixy="0.2" ixz="0" iyz="0"', "2", "principal moments \\[-0.1"),
    ],
)
def test_physically_impossible_inertials_are_refused_at_load(tmp_path, inertia, mass, refusal):
    path = tmp_path / "odd.urdf"
    path.write_text(
        urdf_text(inertial=f'<inertial><origin xyz="0.3 0 0"/><mass value="{mass}"/><inertia {inertia}/></inertial>')
    )
    with pytest.raises(scara_pin.InvalidURDF, match=refusal):
        scara_pin.load_robot(path)


@pytest.mark.parametrize("encoding", ["utf-16", "iso-8859-1"])
def test_other_declared_encodings_load(tmp_path, encoding):
    text = urdf_text(
        links='<link name="pièce"/>',
        joint='<joint name="fixe" type="fixed"><parent link="arm"/><child link="pièce"/></joint>',
    )
    path = tmp_path / "encoded.urdf"
    path.write_bytes(f'<?xml version="1.0" encoding="{encoding}"?>\n{text}'.encode(encoding))
    robot = scara_pin.load_robot(path)
    assert robot.joint_names == ("shoulder",) and robot.nv == 1


def test_a_folder_is_not_a_urdf(tmp_path):
    folder = tmp_path / "arm.urdf"
    folder.mkdir()
    with pytest.raises(scara_pin.RobotNotFound, match="not a URDF file"):
        scara_pin.load_robot(folder)


@pytest.mark.parametrize("scale", [True, "1.2", np.nan, -1.0, None])
def test_mass_scale_must_be_a_positive_number(scara, scale):
    with pytest.raises(scara_pin.InvalidArgument, match="mass scale must be a finite number > 0"):
        scara.with_mass_scale(scale)


def test_numpy_mass_scale_is_a_number(scara):
    np.testing.assert_allclose(
        scara.with_mass_scale(np.float32(1.5)).mass_matrix([0, 0]), 1.5 * scara.mass_matrix([0, 0]), rtol=1e-7
    )


def test_lock_values_must_be_numbers():
    with pytest.raises(scara_pin.InvalidArgument, match="lock values must be numbers"):
        scara_pin.load_robot("scara-4dof", locked_joints={"joint3": "high"})


def test_a_lock_by_name_holds_zero_moved_into_the_limits():
    robot = scara_pin.load_robot("scara-4dof", locked_joints=["joint3", "joint4"])
    assert robot.locked_joints == {"joint3": 0.14, "joint4": 0.0}  # the quill's stroke starts at 0.14 m


# ------------------------------------------------------------------ inertials and variants
@pytest.mark.parametrize("name", ["scara", "panda", "kinova"])  # locked joints, locked fingers, continuous joints
def test_inertials_read_back_reproduce_the_mass_matrix(load, name, rng):
    robot = load(name)
    rebuilt = robot.with_inertials(robot.inertials())
    for _ in range(3):
        q, _ = random_state(robot, rng)
        np.testing.assert_allclose(rebuilt.mass_matrix(q), robot.mass_matrix(q), rtol=0, atol=1e-12)


def test_inertials_are_the_bodies_the_dynamics_see(scara):
    # Table A1: link 2 carries links 3 and 4 (2.0 + 1.5 kg) locked to it; the URDF has 4 bodies.
    bodies = scara.inertials()
    assert list(bodies) == ["joint1", "joint2"]
    assert scara.body_count == 4 and scara.reduced_body_count == 2
    assert bodies["joint1"].mass == pytest.approx(11.4) and bodies["joint2"].mass == pytest.approx(19.5 + 3.5)


def edited_scara(scara):
    """The SCARA with link 2's body replaced by one of other mass, centre and inertia."""
    body = scara_pin.robot.BodyInertial(7.0, np.array([0.1, 0.02, -0.03]), np.diag([0.05, 0.07, 0.09]))
    return scara.with_inertials({"joint2": body}), body


def test_an_edited_inertia_changes_the_dynamics_as_the_hand_model_says(scara):
    edited, body = edited_scara(scara)
    # H22 of a planar link about joint 2: Izz + m (cx^2 + cy^2).
    h22 = body.inertia[2, 2] + body.mass * (body.center[0] ** 2 + body.center[1] ** 2)
    assert edited.mass_matrix([0.4, 1.1])[1, 1] == pytest.approx(h22, rel=1e-12)
    np.testing.assert_allclose(edited.inertials()["joint2"].center, body.center, atol=1e-15)


def test_an_edited_inertia_survives_a_mass_scale(scara):
    edited, body = edited_scara(scara)
    heavy = edited.with_mass_scale(1.3)
    got = heavy.inertials()["joint2"]
    assert got.mass == pytest.approx(1.3 * body.mass, rel=1e-12)
    np.testing.assert_allclose(got.center, body.center, atol=1e-15)
    np.testing.assert_allclose(got.inertia, 1.3 * body.inertia, rtol=1e-12)
    # H is linear in the inertial parameters: every body scaled scales H.
    np.testing.assert_allclose(heavy.mass_matrix([0.3, -0.8]), 1.3 * edited.mass_matrix([0.3, -0.8]), rtol=1e-12)


def test_an_edited_inertia_survives_link_scales_with_its_own_bodys_factors(scara):
    edited, body = edited_scara(scara)
    scaled = edited.with_link_scales([1.1, 0.7, 1.4, 0.9], [1.2, 0.6, 1.3, 0.8])
    got = scaled.inertials()["joint2"]
    assert got.mass == pytest.approx(0.7 * body.mass, rel=1e-12)
    np.testing.assert_allclose(got.inertia, 0.6 * body.inertia, rtol=1e-12)
    assert scaled.inertials()["joint1"].mass == pytest.approx(1.1 * 11.4, rel=1e-12)


def test_payload_and_armature_survive_a_mass_scale_unscaled(scara):
    q = [0.5, -1.3]
    armature = np.array([0.3, 0.1])
    before = scara.with_payload(2.5, [0.01, 0.0, 0.02], [0.01, 0.02, 0.03]).with_armature(armature)
    after = scara.with_mass_scale(1.4).with_payload(2.5, [0.01, 0.0, 0.02], [0.01, 0.02, 0.03])
    np.testing.assert_allclose(before.with_mass_scale(1.4).mass_matrix(q), after.mass_matrix(q) + np.diag(armature))
    np.testing.assert_allclose(before.with_mass_scale(1.4).armature, armature)


@pytest.mark.parametrize(
    "bodies, error, match",
    [
        ({"elbow": (1.0, [0, 0, 0], np.eye(3))}, scara_pin.UnknownJoint, r"unknown joint 'elbow'.*joint1"),
        ({"joint1": (-1.0, [0, 0, 0], np.eye(3))}, scara_pin.InvalidArgument, "mass of 'joint1' must be .* >= 0"),
        ({"joint1": (1.0, [0, 0], np.eye(3))}, scara_pin.InvalidArgument, "center of 'joint1' must be 3 finite"),
        ({"joint1": (1.0, [0, 0, 0], np.eye(2))}, scara_pin.InvalidArgument, r"finite 3 x 3 matrix"),
        ({"joint1": (1.0, [0, 0, 0], [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])}, scara_pin.InvalidArgument, "symmetric"),
        ({"joint1": (1.0, [0, 0, 0], np.diag([1.0, 1.0, -0.1]))}, scara_pin.InvalidArgument, "semi-definite"),
        ({"joint1": (1.0, [0, 0, 0])}, scara_pin.InvalidArgument, r"must be \(mass, center, inertia\)"),
        ([(1.0, [0, 0, 0], np.eye(3))], scara_pin.InvalidArgument, "must be a mapping"),
    ],
)
def test_with_inertials_refuses_bodies_that_are_not_physical(scara, bodies, error, match):
    with pytest.raises(error, match=match):
        scara.with_inertials(bodies)


@pytest.mark.parametrize(("scale", "what"), [(1e300, "too large"), (1e7, "too large"), (1e-300, "too small")])
def test_a_mass_scale_no_physical_mass_takes_is_named(scara, scale, what):
    # 1e300 (an overflowing H) and 1e-300 were both reported as "nothing of mass or inertia moves with" the joints.
    with pytest.raises(
        scara_pin.InvalidArgument, match=re.escape(f"mass scale {scale:g} is {what} for a physical mass")
    ):
        scara.with_mass_scale(scale)


def test_link_scales_no_physical_mass_takes_are_named(scara):
    with pytest.raises(scara_pin.InvalidArgument, match=r"mass_scales .* must be in \[1e-06, 1e\+06\]"):
        scara.with_link_scales(np.full(scara.body_count, 1e300))


def test_the_cli_says_a_mass_scale_is_too_large_on_one_line(capsys):
    from scara_pin.cli import main

    assert main(["simulate", "--mass-scale", "1e300", "--duration", "0.05"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "mass scale 1e+300 is too large for a physical mass" in err, err
