"""URDF of a :class:`~usm_sim.description.RobotDescription`.

The root link ``base_link`` is massless and coincides with the centre link's
frame, so a free-flyer joint can be attached to it (``pinocchio`` adds it with
``JointModelFreeFlyer()``). Between a parent link and link k, joint i places a
massless link ``joint_i_frame`` at the joint centre; a fixed joint then places
``link_k`` at its centre of mass, so every link frame sits at its COM as in
section 2.1.1. Thruster, CAP and tip frames are massless links on fixed joints,
thrust along their x axis (section 2.1.1).

Which frames are thrusters and CAPs, and each thruster's saturation, is not
standard URDF, so two extra top-level elements carry it (URDF parsers such as
urdfdom, and therefore pinocchio and robot_state_publisher, ignore unknown
elements)::

    <usm_thruster frame="thruster_surge_left" max_thrust="40.0"/>
    <usm_cap frame="cap_head"/>

in the order of the description; :class:`usm_motion_control.kinematics.UsmKinematics`
reads them, so controllers need nothing but the URDF.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from .description import BASE_FRAME, RobotDescription, joint_frame_name, link_name
from .tree import fixed_frames, tree_links
from .xml_numbers import fmt


def _link_with_inertia(robot: ET.Element, desc: RobotDescription, i: int) -> None:
    link = ET.SubElement(robot, "link", name=link_name(i))
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(desc.link_mass(i)))
    ixx, iyy, izz = desc.link_inertia(i)
    ET.SubElement(inertial, "inertia", ixx=repr(ixx), iyy=repr(iyy), izz=repr(izz),
                  ixy="0", ixz="0", iyz="0")
    for tag in ("visual", "collision"):
        el = ET.SubElement(link, tag)
        ET.SubElement(el, "origin", xyz="0 0 0", rpy=fmt([0.0, np.pi / 2, 0.0]))
        geometry = ET.SubElement(el, "geometry")
        ET.SubElement(geometry, "cylinder", radius=repr(desc.radius),
                      length=repr(desc.link_lengths[i]))


def _fixed(robot: ET.Element, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    joint = ET.SubElement(robot, "joint", name=f"{child}_fixed", type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=fmt(xyz), rpy=fmt(rpy))


def to_urdf(desc: RobotDescription, name: str = "usm") -> str:
    """The URDF string published on ``/robot_description``."""
    robot = ET.Element("robot", name=name)
    ET.SubElement(robot, "link", name=BASE_FRAME)
    _link_with_inertia(robot, desc, desc.base_link)
    _fixed(robot, BASE_FRAME, link_name(desc.base_link), np.zeros(3))
    for link in tree_links(desc):
        spec = desc.joints[link.joint_index - 1]
        jf = joint_frame_name(link.joint_index)
        joint = ET.SubElement(robot, "joint", name=link.joint, type="revolute")
        ET.SubElement(joint, "parent", link=link.parent)
        ET.SubElement(joint, "child", link=jf)
        ET.SubElement(joint, "origin", xyz=fmt(link.joint_origin), rpy="0 0 0")
        ET.SubElement(joint, "axis", xyz=fmt(link.axis))
        ET.SubElement(joint, "limit", lower=repr(spec.lower), upper=repr(spec.upper),
                      velocity=repr(spec.velocity), effort=repr(spec.effort))
        ET.SubElement(robot, "link", name=jf)
        _link_with_inertia(robot, desc, link.index)
        _fixed(robot, jf, link.name, link.com_in_joint)
    for frame in fixed_frames(desc):
        ET.SubElement(robot, "link", name=frame.name)
        _fixed(robot, frame.link, frame.name, frame.position, frame.rpy)
    for t in desc.thrusters:
        ET.SubElement(robot, "usm_thruster", frame=t.name, max_thrust=repr(t.max_thrust))
    for c in desc.caps:
        ET.SubElement(robot, "usm_cap", frame=c.name)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
