"""The runner's own ROS node: it publishes the path or goal latched and watches the run.

It follows ``/clock``, the recorder's and WLOS's ``/usm/status``, and for a
``stop.goal_tolerance`` the odometry and joint states of each tick, from which
it computes the end-effector's distance to the goal with UsmKinematics built
from ``/robot_description``. It keeps the stamp of the first tick that met each
stop condition (:mod:`.stop_conditions` decides which one stops the run). Its
subscriptions have the recorder's deep queue, so no status or state is lost
however far it lags behind the simulator.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from usm_msgs_py import contract, convert
from usm_msgs_py.lockstep import StampMatcher
from usm_msgs_py.scenario import Scenario
from usm_msgs_py.usm_recorder import recording_qos

from .graph import RECORDER
from .startup_gate import RecorderReport

WATCHER_NODE = "usm_run_scenario"


class Watcher:
    """The runner's own node: publishes the path or goal latched, watches the run."""

    def __init__(self, scenario: Scenario) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(WATCHER_NODE, context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.scenario = scenario
        self.sim_time_ns: int | None = None
        # stamps (ns) of the first tick that met each stop condition
        self.path_complete_ns: int | None = None
        self.goal_reached: tuple[int, float] | None = None     # (stamp, distance)
        self.recorder: RecorderReport | None = None      # the recorder's latest status
        self._kinematics = None
        self._state = StampMatcher(["odom", "joints"], trigger="odom")
        node = self.node
        if scenario.path is not None:
            self.path_pub = node.create_publisher(PathMsg, contract.PATH, contract.LATCHED_QOS)
            self.path_pub.publish(convert.path_to_msg(0, np.array(scenario.path.waypoints)))
        if scenario.goal is not None:
            self.goal_pub = node.create_publisher(PointStamped, contract.GOAL, contract.LATCHED_QOS)
            self.goal_pub.publish(PointStamped(header=convert.header(0, contract.WORLD_FRAME),
                                               point=convert.point_to_msg(scenario.goal)))
        # The stop tick must not depend on how far this node lags behind the
        # simulator: a deep queue, like the recorder's, so no status or state is lost.
        every = recording_qos()
        node.create_subscription(Clock, contract.CLOCK, self._on_clock, contract.STATE_QOS)
        node.create_subscription(DiagnosticArray, contract.STATUS, self._on_status, every)
        if scenario.stop.goal_tolerance is not None and scenario.goal is not None:
            node.create_subscription(String, contract.ROBOT_DESCRIPTION, self._on_description,
                                     contract.LATCHED_QOS)
            node.create_subscription(JointState, contract.JOINT_STATES, self._on_joints, every)
            node.create_subscription(Odometry, contract.ODOM, self._on_odom, every)

    def spin(self, seconds: float) -> None:
        """Handle what arrives during ``seconds`` of wall time (the events executor
        handles one event per ``spin_once``)."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0.0:
            self.executor.spin_once(timeout_sec=left)

    def has_publisher(self, topic: str, node_name: str) -> bool:
        return any(i.node_name == node_name
                   for i in self.node.get_publishers_info_by_topic(topic))

    def has_subscriber(self, topic: str, node_name: str) -> bool:
        return any(i.node_name == node_name
                   for i in self.node.get_subscriptions_info_by_topic(topic))

    def set_sim_parameter(self, name: str, value: Any, timeout: float = 5.0) -> str | None:
        """Set a run-time parameter of the simulator; None on success, else why not."""
        from usm_msgs_py.node_tools import set_remote_parameter
        return set_remote_parameter(self.node, contract.SIM_NODE, name, value, timeout, self.executor)

    def freeze_simulation(self) -> str | None:
        """Stop the simulator stepping where it is (its ``duration`` := the current time).

        The simulator stays up, so everything it published reaches the
        recorder before any node is stopped. None on success, else why not.
        """
        return self.set_sim_parameter("duration", max(self.sim_time_ns or 0, 1) / 1e9)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # -- callbacks ---------------------------------------------------------------------
    def _on_clock(self, msg: Any) -> None:
        self.sim_time_ns = convert.time_from_msg(msg.clock)

    def _on_status(self, msg: Any) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == RECORDER:
                self.recorder = RecorderReport.from_values(values)
            elif (status.name == contract.WLOS_NODE and self.path_complete_ns is None
                  and values.get("path_complete", "").strip().lower() == "true"):
                self.path_complete_ns = convert.time_from_msg(msg.header.stamp)

    def _on_description(self, msg: Any) -> None:
        from usm_motion_control.kinematics import UsmKinematics
        try:
            self._kinematics = UsmKinematics(msg.data)
        except Exception as exc:  # noqa: BLE001 - a bad URDF only disables this stop rule
            self.node.get_logger().warning(f"cannot build kinematics from the description: {exc}")

    def _on_joints(self, msg: Any) -> None:
        self._on_state("joints", msg)

    def _on_odom(self, msg: Any) -> None:
        self._on_state("odom", msg)

    def _on_state(self, name: str, msg: Any) -> None:
        """End-effector distance to the goal from the odometry and joint states of one tick."""
        released = self._state.add(name, convert.time_from_msg(msg.header.stamp), msg)
        kin = self._kinematics
        if released is None or kin is None or self.goal_reached is not None:
            return
        stamp, msgs = released
        joints = dict(zip(msgs["joints"].name, msgs["joints"].position))
        if any(n not in joints for n in kin.joint_names):
            return
        position, quat, _ = convert.odometry_from_msg(msgs["odom"])
        q = np.array([joints[n] for n in kin.joint_names])
        if not convert.finite(position, quat, q):
            return
        kin.update(position, quat, q)
        distance = float(np.linalg.norm(kin.position("end_effector") - np.asarray(self.scenario.goal)))
        if distance <= self.scenario.stop.goal_tolerance:
            self.goal_reached = (stamp, distance)
