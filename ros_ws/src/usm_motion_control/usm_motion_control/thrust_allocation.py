"""ROS 2 node ``thrust_allocation``: thruster forces from the commanded wrench (eq. 3.13).

Inputs, matched by stamp (lockstep, trigger ``/usm/wrench_cmd``):
``/usm/wrench_cmd`` (WrenchStamped, tau_c in ``base_link``) and
``/usm/joint_states`` (q, for T(q)); thruster geometry and limits from
``/robot_description``. Output: ``/usm/thrust_cmd`` (JointState, name =
thruster names in description order, effort = thrust in N), stamped with the
inputs' stamp, and ``/usm/status`` (achievable, residual wrench, saturated
thrusters). An unachievable wrench is allocated in the least-squares sense
within the limits and reported (status WARN + throttled log).

``method``: ``box`` (default: bounded least squares with redistribution) or
``damped_pinv`` (the thesis's eq. 3.13 followed by saturation).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState

from usm_msgs_py import contract
from usm_msgs_py.convert import finite, joint_state_ordered, joint_state_to_msg, wrench_from_msg
from usm_msgs_py.limits import MAX_FORCE
from usm_msgs_py.node_tools import declare, run_node

from .allocation import Allocation, box_allocation, damped_pinv_allocation
from .kinematics import UsmKinematics
from .lockstep_node import Input, InputError, LockstepNode

NODE_NAME = contract.THRUST_ALLOCATION_NODE
METHODS = ("box", "damped_pinv")


class ThrustAllocationNode(LockstepNode):
    def __init__(self) -> None:
        super().__init__(NODE_NAME, replace_model=True, warn_without_model=True)
        self.method = declare(self, "method", "box", "allocator: 'box' (bounded least squares, "
                              "redistributes when a thruster saturates) or 'damped_pinv' "
                              "(eq. 3.13 then saturation)")
        if self.method not in METHODS:
            raise ValueError(f"parameter method must be one of {METHODS}, got {self.method!r}")
        self.damping = declare(self, "damping", 0.01, "lambda of the damped pseudo-inverse of "
                               "eq. 3.13 (method damped_pinv)", 0.0, 10.0)
        exact = declare(self, "lockstep", True, "match inputs by exact stamp (lockstep); false: "
                        "newest joint state on every wrench (real time)")
        self.last_thrust: np.ndarray | None = None
        self.pub_thrust = self.create_publisher(JointState, contract.THRUST_CMD,
                                                contract.COMMAND_QOS)
        self.subscribe_inputs(
            [Input("wrench_cmd", WrenchStamped, contract.WRENCH_CMD, contract.COMMAND_QOS),
             Input("joint_states", JointState, contract.JOINT_STATES, contract.STATE_QOS)],
            trigger="wrench_cmd", exact=exact)

    def on_model(self, kin: UsmKinematics, urdf: str) -> None:
        self.get_logger().info(f"thrusters: {kin.thruster_names}, limits {kin.max_thrust.tolist()} N")

    def _send_thrust(self, stamp: int, thrust: np.ndarray,
                     status: tuple[Publisher, DiagnosticArray]) -> None:
        self.send(stamp, (self.pub_thrust,
                          joint_state_to_msg(stamp, self.kin.thruster_names, effort=thrust)),
                  status)

    def on_tick(self, stamp: int, msgs: dict[str, Any]) -> None:
        hold = self.last_thrust if self.last_thrust is not None else np.zeros(len(self.kin.thruster_names))
        try:
            tau = wrench_from_msg(msgs["wrench_cmd"].wrench)
            if not finite(tau):
                raise InputError("wrench_cmd: non-finite wrench")
            if np.any(np.abs(tau) > MAX_FORCE):
                raise InputError(f"wrench_cmd: beyond +-{MAX_FORCE:g} N (N m): {tau.tolist()}")
            q = joint_state_ordered(msgs["joint_states"], self.kin.joint_names)
            position, quat = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])   # T(q) is in base axes
            self.kin.update(position, quat, q)
            T = self.kin.thruster_matrix()
            if self.method == "box":
                result = box_allocation(T, tau, self.kin.max_thrust)
            else:
                result = damped_pinv_allocation(T, tau, self.kin.max_thrust, self.damping)
        except ValueError as exc:
            self.get_logger().warning(f"input ignored at t={stamp * 1e-9:.3f} s: {exc}; "
                                      "holding the last thrust", throttle_duration_sec=1.0)
            self._send_thrust(stamp, hold, self.status(
                stamp, {}, f"holding the last thrust: {exc}", DiagnosticStatus.WARN))
            return
        if not result.achievable:
            self.get_logger().warning(
                f"wrench not achievable within the thrust limits: residual force "
                f"{np.linalg.norm(result.residual[:3]):.3f} N, torque "
                f"{np.linalg.norm(result.residual[3:]):.3f} N m", throttle_duration_sec=1.0)
        self.last_thrust = result.thrust
        self._send_thrust(stamp, result.thrust, self._report(stamp, result))

    def _report(self, stamp: int, result: Allocation) -> tuple[Publisher, DiagnosticArray] | None:
        saturated = [n for n, s in zip(self.kin.thruster_names, result.saturated) if s]
        values = {"achievable": str(result.achievable).lower(),
                  "residual_force": f"{np.linalg.norm(result.residual[:3]):.6f}",
                  "residual_torque": f"{np.linalg.norm(result.residual[3:]):.6f}",
                  "saturated": ",".join(saturated),
                  "total_thrust": f"{np.sum(np.abs(result.thrust)):.4f}",
                  "method": self.method}
        level = DiagnosticStatus.OK if result.achievable else DiagnosticStatus.WARN
        message = "ok" if result.achievable else "wrench not achievable"
        return self.status(stamp, values, message, level)


def main() -> int:
    return run_node(ThrustAllocationNode)
