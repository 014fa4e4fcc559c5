"""The recorder's ``tf`` deriver: ``/tf`` and ``/usm/thrust_markers`` for Foxglove.

From the recorded ``/robot_description`` (the URDF), ``/usm/odom`` and
``/usm/joint_states`` it writes one ``tf2_msgs/msg/TFMessage`` per state,
stamped with the state's stamp (:class:`.tf_frames.TfFrames`: world ->
base_link, base_link -> every other frame); from ``/usm/thrust`` a
``visualization_msgs/msg/MarkerArray`` with one arrow per thruster in the
thruster's own frame, ``THRUST_SCALE`` m per N along its x axis. Foxglove's 3D
panel then places the URDF's links, the obstacle markers, the path and the
arrows. Messages are read and written as CDR with the rosbags type store
(Jazzy), which knows ``tf2_msgs``; no rclpy. Registered as the
``usm_recorder.derived`` entry point ``tf`` (:mod:`usm_msgs_py.derived_topics`).
"""
from __future__ import annotations

import numpy as np

from usm_msgs_py import contract
from usm_msgs_py.bag import jazzy_typestore

from .tf_frames import TfFrames, thrust_arrows

TF, THRUST_MARKERS = contract.TF, contract.THRUST_MARKERS
THRUST_SCALE = 0.02          # m of arrow per N of thrust: 40 N (saturation) -> 0.8 m


class TfDeriver:
    inputs = (contract.ROBOT_DESCRIPTION, contract.ODOM, contract.JOINT_STATES, contract.THRUST)
    outputs = {TF: contract.DERIVED_TOPICS[TF], THRUST_MARKERS: contract.DERIVED_TOPICS[THRUST_MARKERS]}

    def __init__(self) -> None:
        self.store = jazzy_typestore()
        self.types = self.store.types
        self.frames: TfFrames | None = None
        self._odom: dict[tuple[int, int], object] = {}       # stamp -> odometry, until matched
        self._joints: dict[tuple[int, int], object] = {}

    def feed(self, topic: str, data: bytes) -> list[tuple[str, bytes]]:
        msgtype = contract.TOPICS[topic][0]
        msg = self.store.deserialize_cdr(data, msgtype)
        if topic == contract.ROBOT_DESCRIPTION:
            self.frames = TfFrames(msg.data)
            return []
        if self.frames is None:
            return []
        if topic == contract.THRUST:
            return [(THRUST_MARKERS, self._arrows(msg))]
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        (self._odom if topic == contract.ODOM else self._joints)[stamp] = msg
        if stamp not in self._odom or stamp not in self._joints:
            return []
        odom, joints = self._odom.pop(stamp), self._joints.pop(stamp)
        # a stamp older than the one matched now will not be matched any more
        for pending in (self._odom, self._joints):
            for old in [s for s in pending if s < stamp]:
                del pending[old]
        return [(TF, self._tf(odom, joints))]

    def _tf(self, odom, joints) -> bytes:
        T, kin = self.types, self.frames.kin
        pose = odom.pose.pose
        position = np.array([pose.position.x, pose.position.y, pose.position.z])
        quat = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z,
                         pose.orientation.w])
        by_name = dict(zip(joints.name, joints.position))
        q = np.array([by_name[n] for n in kin.joint_names])
        transforms = [
            T["geometry_msgs/msg/TransformStamped"](
                header=T["std_msgs/msg/Header"](stamp=odom.header.stamp, frame_id=t.parent),
                child_frame_id=t.child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](*map(float, t.translation)),
                    rotation=T["geometry_msgs/msg/Quaternion"](*map(float, t.quat_xyzw))))
            for t in self.frames.transforms(position, quat, q)]
        return self.store.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=transforms),
                                        self.outputs[TF])

    def _arrows(self, thrust) -> bytes:
        T = self.types
        Marker = T["visualization_msgs/msg/Marker"]
        markers = []
        for k, (frame, tip) in enumerate(thrust_arrows(list(thrust.name), np.asarray(thrust.effort),
                                                       THRUST_SCALE)):
            markers.append(Marker(
                header=T["std_msgs/msg/Header"](stamp=thrust.header.stamp, frame_id=frame),
                ns="thrust", id=k, type=Marker.ARROW, action=Marker.ADD,
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](0.0, 0.0, 0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0)),
                scale=T["geometry_msgs/msg/Vector3"](0.02, 0.04, 0.06),     # shaft, head d, head l
                color=T["std_msgs/msg/ColorRGBA"](1.0, 0.5, 0.0, 0.9),
                lifetime=T["builtin_interfaces/msg/Duration"](0, 0), frame_locked=True,
                points=[T["geometry_msgs/msg/Point"](0.0, 0.0, 0.0),
                        T["geometry_msgs/msg/Point"](*map(float, tip))],
                colors=[], texture_resource="", texture=T["sensor_msgs/msg/CompressedImage"](
                    header=T["std_msgs/msg/Header"](stamp=thrust.header.stamp, frame_id=""),
                    format="", data=np.zeros(0, np.uint8)),
                uv_coordinates=[], text="", mesh_resource="",
                mesh_file=T["visualization_msgs/msg/MeshFile"](filename="",
                                                               data=np.zeros(0, np.uint8)),
                mesh_use_embedded_materials=False))
        return self.store.serialize_cdr(T["visualization_msgs/msg/MarkerArray"](markers=markers),
                                        self.outputs[THRUST_MARKERS])
