"""The paper's SCARA, built from its appendix tables with yourdfpy's URDF object model.

Tables A1 (dimensions, masses, inertias), A2 (limits) and A3 (motor time constants) of
Mendes, Kraus and de Pieri (2002) are restated here as data; :func:`build_urdf` turns them
into a :class:`yourdfpy.URDF` and :func:`write_urdf` writes ``urdf/scara.urdf``.
``python -m scara_pin.models.scara`` regenerates the checked-in file; a test compares them.

Modelling choices the tables leave open (also in the README):

* Every joint axis of this arm is parallel to z, so only ``Izz`` of each link enters the
  dynamics. ``Ixx`` and ``Iyy`` are set equal to ``Izz`` (isotropic about the centre of
  mass): a physically realisable inertia, since ``Ixx + Iyy = 2 Izz > Izz`` and
  ``Ixx + Izz > Iyy``, ``Iyy + Izz > Ixx`` (strict triangle inequalities).
* Joint 3 (the quill) moves along -z: a positive displacement lowers the tool; its stroke is
  0.14-0.40 m. Table A2 prints its limit as 6.975 N m, a motor-side torque. We assume a ball
  screw of lead :data:`QUILL_SCREW_LEAD` (0.02 m/rev, ideal efficiency), so the joint force
  limit is ``2 pi * 6.975 / 0.02 = 2191 N``; the URDF records that reduction (2 pi / lead
  rad/m) in joint 3's transmission.
* Table A3's motor time constants have no URDF tag: each joint's motor is named in a
  ``<transmission>`` element (actuator ``joint1_bls72``, ``joint2_bls55`` ...: unique names, the
  motor model after the joint's) and the constants live in
  :data:`MOTORS`, keyed by that name; :func:`scara_pin.load_robot` attaches them to the
  robot as ``Robot.motors``.
* The column height :data:`BASE_HEIGHT` and all visual shapes are for display only; they do
  not change the dynamics of the joints.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yourdfpy

__all__ = [
    "BASE_HEIGHT",
    "JOINT_MOTORS",
    "JOINT_NAMES",
    "LIMITS",
    "LINKS",
    "MOTORS",
    "QUILL_MOTOR_TORQUE",
    "QUILL_SCREW_LEAD",
    "JointLimits",
    "LinkData",
    "MotorTimeConstants",
    "actuator_name",
    "build_urdf",
    "repository_urdf_path",
    "urdf_string",
    "write_urdf",
]


class LinkData(NamedTuple):
    """One row of Table A1.

    Attributes:
        length: joint i to joint i+1 [m].
        center_of_mass: joint i to the centre of mass of link i, along the link [m].
        mass: link mass [kg].
        inertia_zz: inertia about the axis through the centre of mass parallel to z [kg m^2].
    """

    length: float
    center_of_mass: float
    mass: float
    inertia_zz: float


class JointLimits(NamedTuple):
    """One row of Table A2, joint side (rad or m; rad/s or m/s; N m or N)."""

    lower: float
    upper: float
    velocity: float
    effort: float


class MotorTimeConstants(NamedTuple):
    """One row of Table A3.

    Attributes:
        mechanical: mechanical time constant [s].
        electrical: electrical time constant [s].
    """

    mechanical: float
    electrical: float


JOINT_NAMES = ("joint1", "joint2", "joint3", "joint4")

LINKS = (
    LinkData(length=0.25, center_of_mass=0.118, mass=11.4, inertia_zz=0.23),
    LinkData(length=0.25, center_of_mass=0.116, mass=19.5, inertia_zz=0.16),
    LinkData(length=0.0, center_of_mass=0.0, mass=2.0, inertia_zz=0.10),
    LinkData(length=0.0, center_of_mass=0.0, mass=1.5, inertia_zz=0.10),
)

QUILL_MOTOR_TORQUE = 6.975
"""Table A2's printed limit of joint 3, a motor-side torque [N m]."""

QUILL_SCREW_LEAD = 0.02
"""Assumed ball-screw lead of joint 3 [m/rev]; the paper gives no transmission."""

QUILL_REDUCTION = 2.0 * math.pi / QUILL_SCREW_LEAD
"""Motor angle per quill travel [rad/m]: force = torque * reduction."""

LIMITS = (
    JointLimits(lower=-2.25, upper=2.25, velocity=3.0, effort=333.0),
    JointLimits(lower=-1.90, upper=1.90, velocity=3.0, effort=157.0),
    JointLimits(lower=0.14, upper=0.40, velocity=0.88, effort=QUILL_MOTOR_TORQUE * QUILL_REDUCTION),
    JointLimits(lower=-2.50, upper=2.50, velocity=20.0, effort=16.74),
)

MOTORS = {
    "bls72": MotorTimeConstants(mechanical=2.1e-3, electrical=1.1e-3),
    "bls55": MotorTimeConstants(mechanical=1.7e-3, electrical=1.4e-3),
}
"""Table A3, keyed by the actuator name the URDF's transmissions use."""

JOINT_MOTORS = {"joint1": "bls72", "joint2": "bls55", "joint3": "bls55", "joint4": "bls55"}

BASE_HEIGHT = 0.5
"""Height of joint 1 above the floor (the world frame) [m]; it moves no joint's dynamics."""

_LINK_NAMES = ("base_link", "link1", "link2", "link3", "link4")
_COLORS = {
    "base_link": (0.35, 0.35, 0.38, 1.0),
    "link1": (0.95, 0.55, 0.10, 1.0),
    "link2": (0.15, 0.45, 0.80, 1.0),
    "link3": (0.75, 0.75, 0.78, 1.0),
    "link4": (0.20, 0.20, 0.22, 1.0),
}


def _origin(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, 3] = (x, y, z)
    return transform


def _inertial(link: LinkData) -> yourdfpy.Inertial:
    inertia = np.diag([link.inertia_zz] * 3)  # isotropic: see the module docstring
    return yourdfpy.Inertial(origin=_origin(x=link.center_of_mass), mass=link.mass, inertia=inertia)


def _visual(name: str, part: str, origin: np.ndarray, box=None, cylinder=None) -> yourdfpy.Visual:
    geometry = yourdfpy.Geometry(
        box=yourdfpy.Box(size=np.asarray(box, dtype=float)) if box is not None else None,
        cylinder=yourdfpy.Cylinder(radius=cylinder[0], length=cylinder[1]) if cylinder else None,
    )
    material = yourdfpy.Material(name=f"{name}_color", color=yourdfpy.Color(rgba=np.array(_COLORS[name])))
    return yourdfpy.Visual(name=f"{name}_{part}", origin=origin, geometry=geometry, material=material)


def _links() -> list[yourdfpy.Link]:
    l1, l2 = LINKS[0].length, LINKS[1].length
    base = yourdfpy.Link(
        name="base_link",
        visuals=[_visual("base_link", "column", _origin(z=BASE_HEIGHT / 2), cylinder=(0.09, BASE_HEIGHT))],
    )
    link1 = yourdfpy.Link(
        name="link1",
        inertial=_inertial(LINKS[0]),
        visuals=[
            _visual("link1", "arm", _origin(x=l1 / 2, z=0.03), box=(l1, 0.12, 0.06)),
            _visual("link1", "hub", _origin(z=0.03), cylinder=(0.06, 0.06)),
        ],
    )
    link2 = yourdfpy.Link(
        name="link2",
        inertial=_inertial(LINKS[1]),
        visuals=[
            _visual("link2", "arm", _origin(x=l2 / 2, z=0.10), box=(l2, 0.10, 0.07)),
            _visual("link2", "hub", _origin(z=0.08), cylinder=(0.055, 0.11)),
            _visual("link2", "quill_housing", _origin(x=l2, z=0.10), cylinder=(0.05, 0.07)),
        ],
    )
    # The quill frame sits q3 below the link-2 plane; its rod reaches up through link 2.
    quill_length = 0.45
    link3 = yourdfpy.Link(
        name="link3",
        inertial=_inertial(LINKS[2]),
        visuals=[_visual("link3", "rod", _origin(z=quill_length / 2), cylinder=(0.015, quill_length))],
    )
    link4 = yourdfpy.Link(
        name="link4",
        inertial=_inertial(LINKS[3]),
        visuals=[
            _visual("link4", "flange", _origin(z=-0.015), cylinder=(0.035, 0.03)),
            _visual("link4", "finger_a", _origin(x=0.025, z=-0.05), box=(0.012, 0.012, 0.05)),
            _visual("link4", "finger_b", _origin(x=-0.025, z=-0.05), box=(0.012, 0.012, 0.05)),
        ],
    )
    return [base, link1, link2, link3, link4]


def _joints() -> list[yourdfpy.Joint]:
    origins = (_origin(z=BASE_HEIGHT), _origin(x=LINKS[0].length), _origin(x=LINKS[1].length), _origin())
    kinds = ("revolute", "revolute", "prismatic", "revolute")
    axes = ((0, 0, 1), (0, 0, 1), (0, 0, -1), (0, 0, 1))
    joints = []
    for i, name in enumerate(JOINT_NAMES):
        lim = LIMITS[i]
        joints.append(
            yourdfpy.Joint(
                name=name,
                type=kinds[i],
                parent=_LINK_NAMES[i],
                child=_LINK_NAMES[i + 1],
                origin=origins[i],
                axis=np.array(axes[i], dtype=float),
                limit=yourdfpy.Limit(effort=lim.effort, velocity=lim.velocity, lower=lim.lower, upper=lim.upper),
            )
        )
    return joints


def actuator_name(joint: str) -> str:
    """The URDF actuator of ``joint``: ``<joint>_<motor model>``, unique per joint."""
    return f"{joint}_{JOINT_MOTORS[joint]}"


def _add_transmissions(robot_element) -> None:
    """Append one ROS ``<transmission>`` per joint naming its motor (Table A3).

    Actuator names must be unique in a URDF (Drake refuses duplicates), and three joints share
    the bls55 model, so each actuator is named ``<joint>_<motor model>`` (``joint2_bls55``): the
    motor model is the part after the joint's name. yourdfpy 0.0.60 neither parses nor writes
    robot-level transmissions (and its actuator writer drops ``mechanicalReduction``), so these
    elements are added to its XML tree here.
    """
    import lxml.etree as etree

    for name in JOINT_NAMES:
        transmission = etree.SubElement(robot_element, "transmission", name=f"{name}_transmission")
        etree.SubElement(transmission, "type").text = "transmission_interface/SimpleTransmission"
        joint = etree.SubElement(transmission, "joint", name=name)
        etree.SubElement(joint, "hardwareInterface").text = "hardware_interface/EffortJointInterface"
        actuator = etree.SubElement(transmission, "actuator", name=actuator_name(name))
        reduction = QUILL_REDUCTION if name == "joint3" else 1.0
        etree.SubElement(actuator, "mechanicalReduction").text = repr(reduction)


def build_urdf() -> yourdfpy.URDF:
    """Build the 4-DOF SCARA of Tables A1-A2 as a yourdfpy URDF object model."""
    robot = yourdfpy.Robot(name="scara", links=_links(), joints=_joints())
    return yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def urdf_string() -> str:
    """The generated URDF as XML text (what :func:`write_urdf` writes)."""
    import lxml.etree as etree

    header = (
        "<!-- Generated by scara_pin.models.scara from Tables A1-A2 of Mendes, Kraus and de Pieri "
        "(2002). Do not edit: run `python -m scara_pin.models.scara`. -->\n"
    )
    tree = build_urdf().write_xml()
    _add_transmissions(tree.getroot())
    body = etree.tostring(tree, pretty_print=True, encoding="unicode")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + header + body


def repository_urdf_path() -> Path:
    """Where the checked-in copy lives in a source checkout: ``urdf/scara.urdf``."""
    return Path(__file__).resolve().parents[2] / "urdf" / "scara.urdf"


def write_urdf(path: str | Path) -> Path:
    """Write the generated URDF to ``path`` atomically and return the path."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(urdf_string(), encoding="utf-8")
    tmp.replace(path)
    return path


def main() -> None:
    """Regenerate ``urdf/scara.urdf`` in the source checkout."""
    print(write_urdf(repository_urdf_path()))


if __name__ == "__main__":
    main()
