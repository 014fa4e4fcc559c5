"""ROS 2 node ``dynamic_controller``: body-velocity control of the base (eqs. 3.6-3.7).

Inputs, matched by stamp (lockstep, trigger ``/usm/cmd_vel``):
``/usm/cmd_vel`` (TwistStamped, V_ref in ``base_link``), ``/usm/odom`` (twist V
in ``base_link``), ``/usm/joint_states`` (q, for M(q)); the model comes from
``/robot_description`` (URDF, transient-local). Output: ``/usm/wrench_cmd``
(WrenchStamped, tau_c in ``base_link``) stamped with the inputs' stamp, and
``/usm/status`` (integral state, errors, model).

Bad input (NaN/inf, wrong sizes, unknown joint names) is ignored with a
throttled warning; the last good wrench is re-published with the tick's stamp
so that the lockstep simulator keeps stepping.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from usm_msgs_py import contract
from usm_msgs_py.convert import (
    finite,
    joint_state_ordered,
    odometry_from_msg,
    twist_from_msg,
    wrench_stamped_to_msg,
)
from usm_msgs_py.limits import MAX_ANGULAR_RATE, MAX_SPEED
from usm_msgs_py.node_tools import declare, run_node

from .added_mass import AddedMassModel
from .dynamic_control import BodyVelocityController, VelocityGains
from .kinematics import UsmKinematics
from .lockstep_node import Input, InputError, LockstepNode

NODE_NAME = contract.DYNAMIC_CONTROLLER_NODE


def update_model(kin: UsmKinematics, odom: Odometry, joints: JointState) -> np.ndarray:
    """Set ``kin`` to the state of ``odom`` + ``joints``; return the body twist V."""
    position, quat, twist = odometry_from_msg(odom)
    if not finite(position, quat, twist) or np.linalg.norm(quat) < 1e-9:
        raise InputError("odom: non-finite or zero-norm pose/twist")
    q = joint_state_ordered(joints, kin.joint_names)
    kin.update(position, quat, q)
    return twist


class DynamicControllerNode(LockstepNode):
    def __init__(self) -> None:
        super().__init__(NODE_NAME, replace_model=True, warn_without_model=True)
        defaults = VelocityGains()
        gains = VelocityGains(
            kp=declare(self, "kp", defaults.kp.tolist(), "K_P of eq. 3.7, 1/s, diagonal "
                       "[u, v, w, p, q, r] (6 values; Table 5.1 retuned, see docs/path_following.md)"),
            ki=declare(self, "ki", defaults.ki.tolist(), "K_I of eq. 3.7 (Table 5.1's 'K_D'), "
                       "1/s^2, diagonal [u, v, w, p, q, r] (6 values)"),
            reference_feedforward=declare(self, "reference_feedforward", True,
                                          "add dV_ref/dt (backward difference of cmd_vel) to a_b"),
            accel_limit=declare(self, "accel_limit", defaults.accel_limit.tolist(),
                                "clip of dV_ref/dt per axis, m/s^2 and rad/s^2 (6 values)"),
            integral_limit=declare(self, "integral_limit", defaults.integral_limit.tolist(),
                                   "anti-windup clamp of int (V_ref - V) dt per axis, m and rad "
                                   "(6 values)"),
            max_dt=declare(self, "max_dt", 1.0, "a stamp gap longer than this is not integrated "
                           "(that one step is skipped), s", 1e-3, 100.0))
        self.use_added_mass = declare(self, "added_mass", True,
                                      "add the strip-theory added-mass estimate to M11(q)")
        self.reaction_feedforward = declare(
            self, "joint_reaction_feedforward", False,
            "add the joints' rigid-body reaction on the base (M_12 qddot + h_b, pinocchio RNEA; "
            "qddot from the measured joint rates of consecutive ticks) to the wrench")
        self._last_joint_rates: tuple[int, np.ndarray] | None = None
        exact = declare(self, "lockstep", True, "match inputs by exact stamp (lockstep); false: "
                        "newest of each input on every cmd_vel (real time)")
        self.controller = BodyVelocityController(gains)
        self.added_mass: AddedMassModel | None = None
        self.last_wrench = np.zeros(6)
        self.pub_wrench = self.create_publisher(WrenchStamped, contract.WRENCH_CMD,
                                                contract.COMMAND_QOS)
        self.subscribe_inputs(
            [Input("cmd_vel", TwistStamped, contract.CMD_VEL, contract.COMMAND_QOS),
             Input("odom", Odometry, contract.ODOM, contract.STATE_QOS),
             Input("joint_states", JointState, contract.JOINT_STATES, contract.STATE_QOS)],
            trigger="cmd_vel", exact=exact)

    def on_model(self, kin: UsmKinematics, urdf: str) -> None:
        self.added_mass = AddedMassModel(urdf)
        self.get_logger().info(f"model: {kin.n_joints} joints, {len(kin.thruster_names)} thrusters, "
                               f"{len(self.added_mass.cylinders)} link cylinders for added mass")

    def on_tick(self, stamp: int, msgs: dict[str, Any]) -> None:
        try:
            v_ref = twist_from_msg(msgs["cmd_vel"].twist)
            if not finite(v_ref):
                raise InputError("cmd_vel: non-finite twist")
            if np.any(np.abs(v_ref[:3]) > MAX_SPEED) or np.any(np.abs(v_ref[3:]) > MAX_ANGULAR_RATE):
                raise InputError(f"cmd_vel: beyond +-{MAX_SPEED:g} m/s or "
                                 f"+-{MAX_ANGULAR_RATE:g} rad/s: {v_ref.tolist()}")
            v = update_model(self.kin, msgs["odom"], msgs["joint_states"])
            M = self.kin.base_inertia()
            if self.use_added_mass:
                M = M + self.added_mass.matrix(self.kin)
            capacity = np.abs(self.kin.thruster_matrix()) @ self.kin.max_thrust
            ff = self._reaction(stamp, v, msgs["joint_states"]) if self.reaction_feedforward else None
            out = self.controller.update(stamp, v_ref, v, M, wrench_limit=capacity, feedforward=ff)
        except ValueError as exc:          # InputError and the model's own input checks
            self.get_logger().warning(f"input ignored at t={stamp * 1e-9:.3f} s: {exc}; "
                                      "holding the last wrench", throttle_duration_sec=1.0)
            self.send(stamp, (self.pub_wrench, wrench_stamped_to_msg(stamp, self.last_wrench)),
                      self.status(stamp, {}, f"holding the last wrench: {exc}",
                                  DiagnosticStatus.WARN))
            return
        self.last_wrench = out.wrench
        values = {"velocity_error": " ".join(f"{x:.5f}" for x in out.error),
                  "integral": " ".join(f"{x:.5f}" for x in out.integral),
                  "wrench": " ".join(f"{x:.4f}" for x in out.wrench),
                  "added_mass": str(self.use_added_mass).lower()}
        self.send(stamp, (self.pub_wrench, wrench_stamped_to_msg(stamp, out.wrench)),
                  self.status(stamp, values, "tracking"))


    def _reaction(self, stamp: int, v: np.ndarray, joints: JointState) -> np.ndarray:
        """The joints' reaction wrench on the base; qddot is the backward difference of the
        measured joint rates (zero on the first tick and after a gap)."""
        qdot = joint_state_ordered(joints, self.kin.joint_names, "velocity")
        qddot = np.zeros_like(qdot)
        if self._last_joint_rates is not None:
            dt = (stamp - self._last_joint_rates[0]) * 1e-9
            if 0.0 < dt <= self.controller.gains.max_dt:
                qddot = (qdot - self._last_joint_rates[1]) / dt
        self._last_joint_rates = (stamp, qdot)
        return self.kin.base_reaction_wrench(v, qdot, qddot)


def main() -> int:
    return run_node(DynamicControllerNode)
