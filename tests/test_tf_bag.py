"""usm_motion_control.tf_bag: the recorder's /tf and thrust arrows, read back with rosbags."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.tf_bag import THRUST_SCALE, TfDeriver
from usm_msgs_py import contract
from usm_msgs_py.bag import jazzy_typestore

STORE = jazzy_typestore()
T = STORE.types


def _cdr(topic: str, msg) -> bytes:
    return STORE.serialize_cdr(msg, contract.TOPICS[topic][0])


def _header(sec: int, frame: str = "world"):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=0),
                                    frame_id=frame)


def _odom(sec: int, position, quat):
    Pose, Point, Quat = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Point"], \
        T["geometry_msgs/msg/Quaternion"]
    cov = np.zeros(36)
    return T["nav_msgs/msg/Odometry"](
        header=_header(sec), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=Pose(position=Point(*map(float, position)), orientation=Quat(*map(float, quat))),
            covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0),
                                               angular=T["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0)),
            covariance=cov))


def _joints(sec: int, names, position=(), effort=()):
    return T["sensor_msgs/msg/JointState"](header=_header(sec, ""), name=list(names),
                                           position=np.asarray(position, float),
                                           velocity=np.zeros(0), effort=np.asarray(effort, float))


def end_effector_from_tf(tf_msg) -> tuple[np.ndarray, np.ndarray]:
    """The head tip's world pose composed from a TFMessage (world -> base -> end_effector)."""
    by_child = {t.child_frame_id: t for t in tf_msg.transforms}

    def rt(t):
        r, p = t.transform.rotation, t.transform.translation
        return Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix(), np.array([p.x, p.y, p.z])
    R_b, p_b = rt(by_child["base_link"])
    R_e, p_e = rt(by_child["end_effector"])
    assert by_child["base_link"].header.frame_id == "world"
    assert by_child["end_effector"].header.frame_id == "base_link"
    return R_b @ R_e, p_b + R_b @ p_e


def test_one_tf_per_state_matching_the_kinematics(urdf):
    deriver, kin = TfDeriver(), UsmKinematics(urdf)
    rng = np.random.default_rng(7)
    description = T["std_msgs/msg/String"](data=urdf)
    assert deriver.feed(contract.ROBOT_DESCRIPTION, _cdr(contract.ROBOT_DESCRIPTION, description)) == []
    for sec in range(3):
        position, quat = rng.normal(size=3), Rotation.random(random_state=rng).as_quat()
        q = rng.uniform(kin.lower, kin.upper)
        # joint states first this time, odometry first the next: matched by stamp either way
        first = [(contract.JOINT_STATES, _joints(sec, kin.joint_names, q)),
                 (contract.ODOM, _odom(sec, position, quat))]
        if sec % 2:
            first.reverse()
        assert deriver.feed(first[0][0], _cdr(*first[0])) == []
        [(topic, data)] = deriver.feed(first[1][0], _cdr(*first[1]))
        assert topic == "/tf"
        tf = STORE.deserialize_cdr(data, "tf2_msgs/msg/TFMessage")
        assert len(tf.transforms) == len(kin.frame_names)           # one per frame
        assert all(t.header.stamp.sec == sec for t in tf.transforms)
        kin.update(position, quat, q)
        R, p = end_effector_from_tf(tf)
        R_ref, p_ref = kin.pose("end_effector")
        np.testing.assert_allclose(p, p_ref, atol=1e-9)
        np.testing.assert_allclose(R, R_ref, atol=1e-9)


def test_thrust_arrows_one_per_thruster_in_its_frame(urdf):
    deriver, kin = TfDeriver(), UsmKinematics(urdf)
    deriver.feed(contract.ROBOT_DESCRIPTION, _cdr(contract.ROBOT_DESCRIPTION,
                                                  T["std_msgs/msg/String"](data=urdf)))
    thrust = np.linspace(-40.0, 40.0, len(kin.thruster_names))
    [(topic, data)] = deriver.feed(contract.THRUST, _cdr(contract.THRUST,
                                                         _joints(4, kin.thruster_names, effort=thrust)))
    markers = STORE.deserialize_cdr(data, "visualization_msgs/msg/MarkerArray").markers
    assert topic == "/usm/thrust_markers"
    assert [m.header.frame_id for m in markers] == kin.thruster_names
    assert [m.points[1].x for m in markers] == pytest.approx(list(THRUST_SCALE * thrust))
    assert all(m.type == 0 and m.header.stamp.sec == 4 for m in markers)   # ARROW


def test_nothing_before_the_description():
    deriver = TfDeriver()
    assert deriver.feed(contract.ODOM, _cdr(contract.ODOM, _odom(0, (0, 0, 0), (0, 0, 0, 1)))) == []
