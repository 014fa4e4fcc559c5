"""ROS 2 node ``configuration_controller``: body shape from the LOS vector (section 4.1.2).

Builds its kinematic model from ``/robot_description`` (URDF, transient-local).
Inputs, matched by stamp (lockstep): ``/usm/los`` (LOS vector in ``base_link``
axes, from the WLOS node), ``/usm/joint_states`` and ``/usm/odom`` (base pose in
``world``). For every matched stamp it publishes ``/usm/joint_cmd``
(JointState, canonical joint names, position = integrated reference q_ref,
velocity = qdot_ref of eqs. 4.14-4.15) with that stamp, and a status.

``enabled: false`` is the thesis's "CC disabled" case: zero joint references,
still published every tick (the simulator waits for them in lockstep).
The joint-command publisher is created once the model is known.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.lockstep_node import Input, LockstepNode
from usm_msgs_py import contract
from usm_msgs_py.convert import (
    finite,
    joint_state_from_msg,
    joint_state_to_msg,
    odometry_from_msg,
    vector3_from_msg,
)
from usm_msgs_py.node_tools import declare, run_node

from .configuration import ConfigurationController, ConfigurationParams

NODE_NAME = contract.CONFIGURATION_NODE


class ConfigurationControllerNode(LockstepNode):
    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.params = ConfigurationParams(
            curve_factor=declare(self, "curve_factor", 0.3, "curve factor c_f (eq. 4.9, "
                                 "Table 5.1); 0 keeps the body straight", 0.0, 1.0),
            k_ik=declare(self, "k_ik", 0.5, "inverse kinematics gain K_IK of both position "
                         "tasks, 1/s (eqs. 4.14-4.15, Table 5.1)", 0.0, 50.0),
            front_length=declare(self, "front_length", 0.0, "L_f, m; 0: distance base_link -> "
                                 "end_effector in the straight configuration", 0.0, 20.0),
            rear_length=declare(self, "rear_length", 0.0, "L_r, m; 0: distance base_link -> "
                                "rear in the straight configuration", 0.0, 20.0),
            enabled=declare(self, "enabled", True, "false: joints held at zero (CC disabled)"),
            max_joint_acceleration=declare(
                self, "max_joint_acceleration", 0.0, "limit on the change of the joint rate "
                "references, rad/s^2; 0: none (the thesis)", 0.0, 100.0))
        self.controller: ConfigurationController | None = None
        self.pub_cmd = None
        self.last_stamp: int | None = None
        self.subscribe_inputs(
            [Input("los", Vector3Stamped, contract.LOS, contract.STATE_QOS),
             Input("joint_states", JointState, contract.JOINT_STATES, contract.STATE_QOS),
             Input("odom", Odometry, contract.ODOM, contract.STATE_QOS)],
            trigger="los")

    def on_model(self, kin: UsmKinematics, urdf: str) -> None:
        self.controller = ConfigurationController(kin, self.params)
        self.pub_cmd = self.create_publisher(JointState, contract.JOINT_CMD, contract.COMMAND_QOS)
        self.get_logger().info(
            f"model: {kin.n_joints} joints, L_f = {self.controller.front_length:.3f} m, "
            f"L_r = {self.controller.rear_length:.3f} m, c_f = {self.params.curve_factor}, "
            f"K_IK = {self.params.k_ik}, enabled = {self.params.enabled}")

    def _joints(self, msg: JointState) -> np.ndarray | None:
        names, position, _, _ = joint_state_from_msg(msg)
        canonical = self.controller.kin.joint_names
        if len(names) != len(position) or set(canonical) - set(names) or not finite(position):
            self.get_logger().warning("joint_states without finite positions of every joint "
                                      "ignored", throttle_duration_sec=1.0)
            return None
        index = {n: i for i, n in enumerate(names)}
        return position[[index[n] for n in canonical]]

    def on_tick(self, stamp: int, inputs: dict[str, Any]) -> None:
        q = self._joints(inputs["joint_states"])
        position, quat, _ = odometry_from_msg(inputs["odom"])
        los = vector3_from_msg(inputs["los"].vector)
        if q is None:
            self._hold(stamp, "unusable joint states")
            return
        if not finite(position, quat, los) or np.linalg.norm(quat) < 1e-9:
            self.get_logger().warning("non-finite odometry or LOS vector ignored",
                                      throttle_duration_sec=1.0)
            self._hold(stamp, "non-finite odometry or LOS vector")
            return
        dt = 0.0 if self.last_stamp is None else (stamp - self.last_stamp) * 1e-9
        self.last_stamp = stamp
        try:
            q_ref, qdot_ref = self.controller.step(position, quat, q, los, dt)
        except ValueError as exc:          # numpy's LinAlgError included
            self.get_logger().warning(f"configuration step failed: {exc}; holding the joints",
                                      throttle_duration_sec=1.0)
            self._hold(stamp, f"configuration step failed: {exc}")
            return
        self.send(stamp, (self.pub_cmd, joint_state_to_msg(stamp, self.controller.kin.joint_names,
                                                           position=q_ref, velocity=qdot_ref)),
                  self.status(stamp, {"enabled": str(self.params.enabled).lower(),
                                      "max_joint_reference": f"{np.max(np.abs(q_ref)):.6f}"},
                              "bending" if self.params.enabled else "disabled: joints held at zero"))

    def _hold(self, stamp: int, why: str) -> None:
        """Answer the tick anyway (the lockstep simulator waits for it): the last
        joint references (zero before the first), at rest; status WARN saying ``why``."""
        held = self.controller.q_ref
        n = self.controller.kin.n_joints
        self.send(stamp, (self.pub_cmd, joint_state_to_msg(
            stamp, self.controller.kin.joint_names,
            position=np.zeros(n) if held is None else held, velocity=np.zeros(n))),
            self.status(stamp, {"enabled": str(self.params.enabled).lower()},
                        f"holding the joints: {why}", DiagnosticStatus.WARN))


def main() -> int:
    return run_node(ConfigurationControllerNode)
