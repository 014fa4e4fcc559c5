"""ROS 2 node ``usm_foxglove``: the live scene over the Foxglove WebSocket protocol.

Serves, with ``foxglove-sdk``, on ``ws://HOST:PORT`` (parameters ``host``,
default 127.0.0.1, and ``port``, default 8765, 0 for any free one; the URL is
logged and printed):

* ``/scene`` (``foxglove.SceneUpdate``): the robot's links and thrust arrows
  at most every ``publish_period`` wall seconds, from ``/robot_description``,
  ``/usm/odom``, ``/usm/joint_states`` and ``/usm/thrust``; the obstacles
  (``/usm/obstacles``), the accepted path (``/usm/path_active``) and goal
  (``/usm/goal_active``) when they change and every second for clients that
  join later (:mod:`usm_guidance.foxglove_scene`);
* ``/tf`` (``foxglove.FrameTransforms``): world -> base_link -> every frame
  (:class:`usm_motion_control.tf_frames.TfFrames`), for panels that follow a frame.

In Foxglove: Open connection, Foxglove WebSocket, that URL; a 3D panel shows the
robot swimming. Started by ``scripts/run_scenario.sh ... --realtime --foxglove``
or on its own next to a live graph. It is a viewer only: nothing waits for it,
so a lockstep run without it is not slowed.
"""
from __future__ import annotations

import time

import foxglove
import numpy as np
from foxglove import messages as fg
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from usm_motion_control.tf_frames import TfFrames
from usm_msgs_py import contract
from usm_msgs_py.convert import (
    finite,
    joint_state_ordered,
    obstacles_from_markers,
    odometry_from_msg,
    path_from_msg,
    time_from_msg,
    vector3_from_msg,
)
from usm_msgs_py.node_tools import declare, run_node

from .foxglove_scene import RobotScene, obstacles_update, path_update

NODE_NAME = "usm_foxglove"
STATIC_PERIOD = 1.0          # s wall between re-sends of the obstacles, path and goal


class FoxgloveNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        host = declare(self, "host", "127.0.0.1", "address the WebSocket server listens on")
        port = declare(self, "port", 8765, "port of the WebSocket server (0: any free one)",
                       0, 65535)
        self.period = declare(self, "publish_period", 0.05,
                              "s (wall) at least between two robot scene updates", 0.0, 10.0)
        self.server = foxglove.start_server(name="usm", host=host, port=port)
        self.url = f"ws://{host}:{self.server.port}"
        self.scene = SceneUpdateChannel("/scene")
        self.tf = FrameTransformsChannel("/tf")
        self.robot: RobotScene | None = None
        self.frames: TfFrames | None = None
        self.joints: dict[int, np.ndarray] = {}
        self.thrust: np.ndarray | None = None
        self.static: dict[str, fg.SceneUpdate] = {}
        self.waypoints = self.goal = None
        self.last_sent = 0.0
        latched, state = contract.LATCHED_QOS, contract.STATE_QOS
        self.create_subscription(String, contract.ROBOT_DESCRIPTION, self.on_description, latched)
        self.create_subscription(MarkerArray, contract.OBSTACLES, self.on_obstacles, latched)
        self.create_subscription(Path, contract.PATH_ACTIVE, self.on_path, latched)
        self.create_subscription(PointStamped, contract.GOAL_ACTIVE, self.on_goal, latched)
        self.create_subscription(JointState, contract.JOINT_STATES, self.on_joints, state)
        self.create_subscription(JointState, contract.THRUST, self.on_thrust, state)
        self.create_subscription(Odometry, contract.ODOM, self.on_odom, state)
        self.create_timer(STATIC_PERIOD, self.send_static)
        self.get_logger().info(f"Foxglove: Open connection, Foxglove WebSocket, {self.url}")
        print(f"usm_foxglove: open Foxglove and connect to {self.url}", flush=True)

    def on_description(self, msg: String) -> None:
        self.frames = TfFrames(msg.data)
        self.robot = RobotScene(self.frames.kin, msg.data)      # one kinematic model for both

    def on_obstacles(self, msg: MarkerArray) -> None:
        try:
            self.static["obstacles"] = obstacles_update(obstacles_from_markers(msg))
        except ValueError as exc:
            self.get_logger().warning(f"obstacles not shown: {exc}")
            return
        self.send_static()

    def on_path(self, msg: Path) -> None:
        self.waypoints = path_from_msg(msg)
        self.static["path"] = path_update(self.waypoints, self.goal)
        self.send_static()

    def on_goal(self, msg: PointStamped) -> None:
        self.goal = vector3_from_msg(msg.point)
        self.static["path"] = path_update(self.waypoints, self.goal)
        self.send_static()

    def send_static(self) -> None:
        for update in self.static.values():
            self.scene.log(update)

    def on_joints(self, msg: JointState) -> None:
        if self.robot is None:
            return
        try:
            q = joint_state_ordered(msg, self.robot.kin.joint_names)
        except ValueError:
            return
        self.joints[time_from_msg(msg.header.stamp)] = q       # until its odometry comes
        while len(self.joints) > 20:
            self.joints.pop(next(iter(self.joints)))

    def on_thrust(self, msg: JointState) -> None:
        if self.robot is not None and finite(np.asarray(msg.effort)):
            self.thrust = np.asarray(msg.effort, float)

    def on_odom(self, msg: Odometry) -> None:
        stamp = time_from_msg(msg.header.stamp)
        now = time.monotonic()
        if self.robot is None or stamp not in self.joints or now - self.last_sent < self.period:
            return
        position, quat, _ = odometry_from_msg(msg)
        if not finite(position, quat) or np.linalg.norm(quat) < 1e-9:
            return
        q = self.joints[stamp]
        self.last_sent = now
        self.scene.log(self.robot.update(stamp, position, quat, q, self.thrust))
        ts = fg.Timestamp(stamp // 10**9, stamp % 10**9)
        self.tf.log(fg.FrameTransforms(transforms=[
            fg.FrameTransform(timestamp=ts, parent_frame_id=t.parent, child_frame_id=t.child,
                              translation=fg.Vector3(x=float(t.translation[0]),
                                                     y=float(t.translation[1]),
                                                     z=float(t.translation[2])),
                              rotation=fg.Quaternion(x=float(t.quat_xyzw[0]),
                                                     y=float(t.quat_xyzw[1]),
                                                     z=float(t.quat_xyzw[2]),
                                                     w=float(t.quat_xyzw[3])))
            for t in self.frames.transforms(position, quat, q)]))

    def on_shutdown(self) -> None:
        self.server.stop()


def main() -> int:
    return run_node(FoxgloveNode)
