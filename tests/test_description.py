"""The robot description and its two generated models (URDF, MJCF), and describe.sh."""
from __future__ import annotations

import math
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from usm_motion_control.kinematics import UsmKinematics
from usm_sim.describe_cli import markdown_tables
from usm_sim.description import (
    DescriptionError,
    default_description_path,
    description_from_dict,
    link_name,
    load_description,
)
from usm_sim.mjcf import to_mjcf
from usm_sim.urdf import to_urdf

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def desc():
    return load_description()


@pytest.fixture(scope="module")
def mj(desc):
    return mujoco.MjModel.from_xml_string(to_mjcf(desc))


def raw_default() -> dict:
    return yaml.safe_load(default_description_path().read_text())


# -- the default robot ----------------------------------------------------------------
def test_default_robot_is_the_documented_one(desc):
    assert desc.n_links == 9 and desc.n_joints == 8 and len(desc.thrusters) == 7
    assert desc.link_lengths == (0.4, 0.3, 0.3, 0.3, 0.4, 0.3, 0.3, 0.3, 0.4)
    assert desc.radius == 0.085 and desc.base_link == 4
    assert [j.axis for j in desc.joints] == ["y", "z"] * 4
    assert all(t.max_thrust == 40.0 for t in desc.thrusters)
    assert desc.total_length == pytest.approx(3.0)
    assert desc.total_mass == pytest.approx(68.094, abs=1e-3)
    assert [c.name for c in desc.caps] == ["cap_head", "cap_base", "cap_tail"]


def test_masses_and_inertias(desc):
    for i in range(desc.n_links):
        r, L = desc.radius, desc.link_lengths[i]
        m = desc.fluid_density * math.pi * r**2 * L          # neutrally buoyant
        assert desc.link_mass(i) == pytest.approx(m, rel=1e-14)
        ixx, iyy, izz = desc.link_inertia(i)
        assert ixx == pytest.approx(m * r**2 / 2, rel=1e-14)
        assert iyy == izz == pytest.approx(m * (3 * r**2 + L**2) / 12, rel=1e-14)
    assert desc.total_mass == pytest.approx(sum(desc.link_mass(i) for i in range(desc.n_links)))


def test_mujoco_bodies_carry_the_description_inertia(desc, mj):
    for i in range(desc.n_links):
        body = mj.body(link_name(i))
        assert body.mass[0] == pytest.approx(desc.link_mass(i), rel=1e-12)
        np.testing.assert_allclose(body.inertia, desc.link_inertia(i), rtol=1e-12)
        np.testing.assert_allclose(body.ipos, 0.0, atol=1e-15)     # body frame at the COM
        geom = mj.geom(f"{link_name(i)}_geom")
        assert geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
        np.testing.assert_allclose(geom.size[:2], [desc.radius, desc.link_lengths[i] / 2])
        # the geom's volume times the fluid density is the link's mass: neutral buoyancy
        volume = math.pi * geom.size[0] ** 2 * 2 * geom.size[1]
        assert desc.fluid_density * volume == pytest.approx(desc.link_mass(i), rel=1e-12)
    assert sum(mj.body_mass) == pytest.approx(desc.total_mass, rel=1e-12)


def test_urdf_parses_with_pinocchio(desc):
    urdf = to_urdf(desc)
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    assert (model.nq, model.nv) == (7 + 8, 6 + 8)
    assert pin.computeTotalMass(model) == pytest.approx(desc.total_mass, rel=1e-12)
    # Each link is fixed to one pinocchio joint (its own revolute joint, or the
    # free flyer for the base link), which carries that link's inertia at the
    # link frame, i.e. at the COM.
    for i in range(desc.n_links):
        frame = model.frames[model.getFrameId(link_name(i))]
        inertia = model.inertias[frame.parentJoint]
        assert inertia.mass == pytest.approx(desc.link_mass(i), rel=1e-12)
        np.testing.assert_allclose(inertia.lever, frame.placement.translation, atol=1e-15)
        np.testing.assert_allclose(frame.placement.rotation, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(np.diag(inertia.inertia), desc.link_inertia(i), rtol=1e-12)
        np.testing.assert_allclose(inertia.inertia - np.diag(np.diag(inertia.inertia)), 0.0, atol=1e-15)


def test_urdf_is_a_well_formed_tree(desc):
    root = ET.fromstring(to_urdf(desc))
    links = [el.get("name") for el in root.findall("link")]
    assert len(links) == len(set(links))
    children = [j.find("child").get("link") for j in root.findall("joint")]
    assert sorted(children + ["base_link"]) == sorted(links)       # every link but the root has one parent
    revolute = {j.get("name"): j for j in root.findall("joint") if j.get("type") == "revolute"}
    assert sorted(revolute) == sorted(desc.joint_names)
    for name, spec in zip(desc.joint_names, desc.joints):
        limit = revolute[name].find("limit")
        assert float(limit.get("lower")) == spec.lower and float(limit.get("upper")) == spec.upper
        assert float(limit.get("velocity")) == spec.velocity and float(limit.get("effort")) == spec.effort
    assert [el.get("frame") for el in root.findall("usm_thruster")] == desc.thruster_names
    assert [float(el.get("max_thrust")) for el in root.findall("usm_thruster")] == \
        [t.max_thrust for t in desc.thrusters]


def test_mjcf_compiles_and_names_match_the_urdf(desc, mj):
    kin = UsmKinematics(to_urdf(desc))
    assert (mj.nq, mj.nv) == (7 + 8, 6 + 8)
    bodies = {mj.body(i).name for i in range(1, mj.nbody)}
    sites = {mj.site(i).name for i in range(mj.nsite)}
    assert bodies == {link_name(i) for i in range(desc.n_links)}
    assert bodies | sites == set(kin.frame_names) and not bodies & sites
    assert mj.joint(0).name == "root" and mj.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert mj.body(mj.jnt_bodyid[0]).name == link_name(desc.base_link)
    for name, spec in zip(desc.joint_names, desc.joints):
        joint = mj.joint(name)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_array_equal(joint.range, [spec.lower, spec.upper])
    for t in desc.thrusters:
        act = mj.actuator(t.name)
        assert act.trntype[0] == mujoco.mjtTrn.mjTRN_SITE
        assert mj.site(act.trnid[0]).name == t.name
        np.testing.assert_array_equal(act.ctrlrange, [-t.max_thrust, t.max_thrust])
        np.testing.assert_array_equal(act.gear, [1, 0, 0, 0, 0, 0])
    for name, spec in zip(desc.joint_names, desc.joints):
        servo = mj.actuator(f"{name}_servo")
        assert mj.joint(servo.trnid[0]).name == name
        np.testing.assert_array_equal(servo.forcerange, [-spec.effort, spec.effort])
    assert mj.nu == len(desc.thrusters) + desc.n_joints


def test_thruster_matrix_straight_matches_kinematics(desc):
    kin = UsmKinematics(to_urdf(desc))
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    np.testing.assert_allclose(desc.thruster_matrix_straight(), kin.thruster_matrix(), atol=1e-12)


def test_markdown_tables(desc):
    text = markdown_tables(desc)
    for needle in ("| `link_0` | 0.400 | -1.300 |", "| `joint_1` | link_0 - link_1 | -1.100 | y (pitch)",
                   "| `thruster_roll` | link_4 |", "| `cap_head` | link_8 |", "| total mass",
                   "T(q=0) rank, condition number | 6, "):
        assert needle in text, needle
    assert text.count("\n| `joint_") == desc.n_joints


# -- bad robot files ----------------------------------------------------------------------
def _edit(path: list, value):
    data = raw_default()
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is None:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


BAD_ROBOTS = [
    ("negative-link-length", _edit(["link_lengths", 2], -0.3), "robot.link_lengths[2]: must be > 0, got -0.3"),
    ("joints-count", _edit(["joints"], raw_default()["joints"][:7]), "robot.joints: need 8 joints for 9 links, got 7"),
    ("axis-x", _edit(["joints", 3, "axis"], "x"), "robot.joints[3].axis: must be 'y' (pitch) or 'z' (yaw), got 'x'"),
    ("duplicate-thruster", _edit(["thrusters", 3, "name"], "thruster_surge_left"),
     "robot.thrusters[3].name: 'thruster_surge_left' is already the name of robot.thrusters[0]"),
    ("thruster-link-12", _edit(["thrusters", 1, "link"], 12), "robot.thrusters[1].link: must be a link index in [0, 8], got 12"),
    ("cap-reserved-name", _edit(["caps", 0, "name"], "end_effector"), "robot.caps[0].name: 'end_effector' is reserved"),
    ("missing-radius", _edit(["radius"], None), "robot.radius: missing"),
    ("unknown-field", dict(raw_default(), colour="red"), "robot.colour: unknown field"),
    ("limits-wrong-way", _edit(["joints", 0, "lower"], 0.5), "robot.joints[0]: limits must satisfy lower < 0 < upper"),
    ("thruster-position-2d", _edit(["thrusters", 0, "position"], [0.0, 0.1]), "robot.thrusters[0].position: must be a list of 3 numbers"),
    ("zero-thrust", _edit(["thrusters", 2, "max_thrust"], 0), "robot.thrusters[2].max_thrust: must be > 0, got 0.0"),
    ("base-out-of-range", _edit(["base_link"], 9), "robot.base_link: must be a link index in [0, 8], got 9"),
    ("nan-density", _edit(["fluid_density"], float("nan")), "robot.fluid_density: must be finite"),
    ("thruster-unknown-key", _edit(["thrusters", 0, "gain"], 2.0), "robot.thrusters[0].gain: unknown field"),
]


@pytest.mark.parametrize("data, message", [b[1:] for b in BAD_ROBOTS], ids=[b[0] for b in BAD_ROBOTS])
def test_bad_robot_rejected_with_field_named(tmp_path, data, message):
    with pytest.raises(DescriptionError) as info:
        description_from_dict(data)
    assert message in str(info.value)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(DescriptionError) as info:
        load_description(path)
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)


def test_unreadable_robot_files(tmp_path):
    with pytest.raises(DescriptionError, match="cannot read"):
        load_description(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("radius: [0.1\n")
    with pytest.raises(DescriptionError, match="cannot read"):
        load_description(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(DescriptionError, match="must be a mapping"):
        load_description(bad)


# -- describe.sh ----------------------------------------------------------------------------
@pytest.mark.integration
def test_describe_sh_writes_both_models(tmp_path, desc):
    mjcf, urdf = tmp_path / "usm.xml", tmp_path / "usm.urdf"
    result = subprocess.run([str(REPO / "scripts" / "describe.sh"), "--mjcf", str(mjcf), "--urdf", str(urdf)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert mjcf.read_text() == to_mjcf(desc) and urdf.read_text() == to_urdf(desc)
    mujoco.MjModel.from_xml_path(str(mjcf))
    pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())


@pytest.mark.integration
def test_describe_sh_custom_robot_and_table(tmp_path):
    data = raw_default()
    data["radius"] = 0.1
    robot = tmp_path / "fat.yaml"
    robot.write_text(yaml.safe_dump(data))
    urdf = tmp_path / "fat.urdf"
    result = subprocess.run([str(REPO / "scripts" / "describe.sh"), "--robot", str(robot),
                             "--urdf", str(urdf), "--table"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'radius="0.1"' in urdf.read_text()
    assert "| body radius | 0.100 m |" in result.stdout


@pytest.mark.integration
def test_describe_sh_reports_a_bad_robot(tmp_path):
    robot = tmp_path / "bad.yaml"
    robot.write_text(yaml.safe_dump(_edit(["joints", 3, "axis"], "x")))
    result = subprocess.run([str(REPO / "scripts" / "describe.sh"), "--robot", str(robot), "--table"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "robot.joints[3].axis" in result.stderr
    nothing = subprocess.run([str(REPO / "scripts" / "describe.sh")], capture_output=True, text=True,
                             timeout=120)
    assert nothing.returncode == 2 and "give --mjcf, --urdf and/or --table" in nothing.stderr


def test_readme_tables_are_the_generated_ones(desc):
    """The robot section of docs/simulator.md is pasted from ``describe.sh --table``; keep it in sync."""
    doc = (REPO / "docs" / "simulator.md").read_text()
    section = doc[doc.index("<!-- section: robot -->"):doc.index("<!-- end section: robot -->")]
    assert markdown_tables(desc).strip() in section
