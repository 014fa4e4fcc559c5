"""The two models made from one description agree frame by frame.

pinocchio (``UsmKinematics`` built from ``to_urdf``) and MuJoCo (``to_mjcf``)
must give the same pose in ``world`` for every frame: links are MuJoCo bodies
(``xpos``/``xmat``), every other frame (base_link, joint frames, end-effector,
rear, thrusters, CAPs) a MuJoCo site. Checked over random base poses and
joint angles within the limits, for the default robot and for a deliberately
different one (base at a non-centre link, odd thruster orientations).
"""
from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_motion_control.kinematics import UsmKinematics
from usm_sim.description import RobotDescription, description_from_dict, link_name, load_description
from usm_sim.mjcf import to_mjcf
from usm_sim.urdf import to_urdf

N_SAMPLES = 60
POS_TOL = 1e-9      # m
ROT_TOL = 1e-9      # rad


def variant_description() -> RobotDescription:
    """5 links of unequal length, base on link 1, yaw-pitch-yaw-yaw joints,
    thrusters with arbitrary orientations and offsets."""
    joint = {"lower": -1.2, "upper": 0.9, "velocity": 1.0, "effort": 50.0}
    return description_from_dict({
        "radius": 0.06, "link_lengths": [0.25, 0.5, 0.35, 0.2, 0.3], "base_link": 1,
        "fluid_density": 1025.0,
        "joints": [dict(joint, axis=a) for a in ("z", "y", "z", "z")],
        "thrusters": [
            {"name": "t_a", "link": 0, "position": [0.05, 0.07, -0.02],
             "rpy": [0.3, -0.2, 1.1], "max_thrust": 30.0},
            {"name": "t_b", "link": 3, "position": [-0.04, 0.0, 0.03],
             "rpy": [-1.0, 0.7, -2.5], "max_thrust": 20.0},
            {"name": "t_c", "link": 4, "position": [0.0, 0.0, 0.0], "max_thrust": 10.0},
        ],
        "caps": [{"name": "cap_x", "link": 2, "position": [0.1, 0.02, -0.03]}],
        "hydrodynamics": {"drag": "strip", "normal_drag": 1.0, "skin_friction": 0.004,
                          "end_drag": 0.9, "stations": 3},
    })


ROBOTS = {"usm9": load_description, "variant": variant_description}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def models(request):
    desc = ROBOTS[request.param]()
    kin = UsmKinematics(to_urdf(desc))
    model = mujoco.MjModel.from_xml_string(to_mjcf(desc))
    return desc, kin, model


def mujoco_state(model: mujoco.MjModel, position, quat_xyzw, joint_names, q) -> mujoco.MjData:
    """Set qpos by joint name (free joint "root": pos + quat wxyz) and run the kinematics."""
    data = mujoco.MjData(model)
    adr = model.joint("root").qposadr[0]
    data.qpos[adr:adr + 3] = position
    x, y, z, w = quat_xyzw
    data.qpos[adr + 3:adr + 7] = [w, x, y, z]
    for name, value in zip(joint_names, q):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    return data


def rotation_error(R1: np.ndarray, R2: np.ndarray) -> float:
    """Angle of R1^T R2, rad."""
    return float(Rotation.from_matrix(R1.T @ R2).magnitude())


def mujoco_frames(model: mujoco.MjModel) -> tuple[list[str], list[str]]:
    bodies = [model.body(i).name for i in range(1, model.nbody)]
    sites = [model.site(i).name for i in range(model.nsite)]
    return bodies, sites


def test_every_frame_exists_in_both_models(models):
    desc, kin, model = models
    bodies, sites = mujoco_frames(model)
    assert sorted(bodies) == sorted(link_name(i) for i in range(desc.n_links))
    assert len(set(bodies) | set(sites)) == len(bodies) + len(sites)
    assert sorted(bodies + sites) == sorted(kin.frame_names)
    assert [model.joint(i).name for i in range(model.njnt)][0] == "root"
    assert sorted(model.joint(i).name for i in range(1, model.njnt)) == sorted(desc.joint_names)


def test_forward_kinematics_agree_for_every_frame(models):
    desc, kin, model = models
    bodies, sites = mujoco_frames(model)
    rng = np.random.default_rng(20180601)
    worst_pos, worst_rot = 0.0, 0.0
    for sample in range(N_SAMPLES):
        position = rng.uniform(-20.0, 20.0, 3)
        quat = Rotation.random(random_state=rng).as_quat()
        q = rng.uniform(kin.lower, kin.upper)
        if sample == 0:           # include the straight configuration and the extremes
            q = np.zeros(kin.n_joints)
        elif sample == 1:
            q = kin.upper.copy()
        elif sample == 2:
            q = kin.lower.copy()
        kin.update(position, quat, q)
        data = mujoco_state(model, position, quat, kin.joint_names, q)
        for name in bodies:
            R, p = kin.pose(name)
            body = data.body(name)
            worst_pos = max(worst_pos, float(np.linalg.norm(p - body.xpos)))
            worst_rot = max(worst_rot, rotation_error(R, body.xmat.reshape(3, 3)))
        for name in sites:
            R, p = kin.pose(name)
            site = data.site(name)
            worst_pos = max(worst_pos, float(np.linalg.norm(p - site.xpos)))
            worst_rot = max(worst_rot, rotation_error(R, site.xmat.reshape(3, 3)))
    print(f"\n[{model.nbody - 1} bodies + {model.nsite} sites, {N_SAMPLES} configurations] "
          f"worst position error {worst_pos:.2e} m, worst rotation error {worst_rot:.2e} rad")
    assert worst_pos < POS_TOL
    assert worst_rot < ROT_TOL


def test_joint_rotates_child_about_parent_axis(models):
    """Convention of section 2.1.1: q_i turns link i relative to link i-1 about
    +axis of joint i (expressed in link i-1's frame), front and rear chain alike."""
    desc, kin, _ = models
    for i, spec in enumerate(desc.joints, start=1):
        q = np.zeros(kin.n_joints)
        q[i - 1] = 0.4
        kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), q)
        R_parent, _ = kin.pose(link_name(i - 1))
        R_child, _ = kin.pose(link_name(i))
        relative = Rotation.from_matrix(R_parent.T @ R_child).as_rotvec()
        axis = {"y": [0.0, 1.0, 0.0], "z": [0.0, 0.0, 1.0]}[spec.axis]
        np.testing.assert_allclose(relative, 0.4 * np.array(axis), atol=1e-12)


def test_straight_geometry(models):
    """With q = 0 every link centre lies on base_link's x axis at the tabulated x,
    and the end-effector/rear frames are at the tips."""
    desc, kin, _ = models
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    centres = desc.link_centres_straight()
    for i in range(desc.n_links):
        np.testing.assert_allclose(kin.position(link_name(i)), [centres[i], 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(kin.position("end_effector")[0] - kin.position("rear")[0],
                               desc.total_length, atol=1e-12)
    np.testing.assert_allclose(kin.position(desc.joint_names[0] + "_frame"),
                               [desc.joint_positions_straight()[0], 0.0, 0.0], atol=1e-12)
