"""ROS 2 node ``ca_planner``: inverse-kinematics collision avoidance (section 4.2).

Inputs:

* ``/robot_description`` (URDF, transient-local): the kinematic model;
* ``/usm/obstacles`` (MarkerArray, transient-local): the obstacles
  (:func:`usm_msgs_py.convert.obstacles_from_markers`); an empty array means
  none.  A goal is only accepted once the obstacles are known;
* ``/usm/goal`` (PointStamped in ``world``, transient-local): the end-effector
  goal.  Rejected with an error log, keeping the previous goal (or none), when
  it is not finite, not in ``world``, inside an obstacle or closer than R_o
  of ``cap_head`` to one;
* ``/usm/odom`` + ``/usm/joint_states``, matched by stamp (lockstep);
* with ``follow_guidance`` (path following among obstacles, started so by the
  runner) also ``/usm/nominal/cmd_vel`` and ``/usm/nominal/joint_cmd``, the
  WLOS and configuration nodes' commands, which it filters through the
  whole-body clearance (:meth:`CaPlanner.follow`); no goal is needed.

State messages are only taken in once the model and the obstacles are known
(and, with ``wait_for_goal``, once a goal has been received and accepted or
rejected): in lockstep the simulator re-publishes the first state until it
is answered, so a run starts from the same instant every time.  A state
whose stamp was already answered is answered again with the same messages
(no second planning step), so a subscriber that matched late still gets it.
From then on, for every matched stamp it publishes, with that stamp:

* ``/usm/cmd_vel`` (TwistStamped, body-fixed base twist reference, ``base_link``);
* ``/usm/joint_cmd`` (JointState, canonical joint names, position = integrated
  q_ref, velocity = qdot_ref);
* ``/usm/status`` (name ``ca_planner``; keys ``active_tasks`` = comma-separated
  CAP names whose CA task is active, ``distance/<cap>`` = signed distance to
  the closest obstacle in m, ``r_o/<cap>`` = its R_o in m,
  ``distance_to_goal`` (end-effector, m; ``nan`` without a goal),
  ``goal_reached``, ``speed_scale``, ``goal``).

Without a goal, or once it is reached, the twist is zero and the joints are
held: every tick is answered, the simulator never waits for this node.

Parameters (see the ``declare`` calls): ``caps``, ``r_o``, ``k_ca`` (defaults
of every CAP), ``<cap>.r_o`` and ``<cap>.k_ca`` (per-CAP overrides, e.g.
``cap_head.r_o``), ``k_dir``, ``max_linear_speed``, ``max_angular_speed``,
``goal_tolerance``, ``wait_for_goal``, ``ca_per_part``, ``ca_method`` and the
``whole_body`` ones (``d_min``, ``k_clearance``, ``influence``, ``joint_margin``,
``k_joint_limit``, ``posture_gain``, ``deadlock_window``,
``deadlock_min_progress``, ``detour_clearance``); with ``whole_body`` the
status also has ``body_distance``, ``deadlocks``, ``escapes`` and ``target``
(the directional task's current sub-goal or goal).  The algorithm is
:mod:`usm_guidance.ca_planner`.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.lockstep_node import Input, LockstepNode
from usm_msgs_py import contract
from usm_msgs_py.convert import (
    finite,
    joint_state_ordered,
    joint_state_to_msg,
    obstacles_from_markers,
    odometry_from_msg,
    point_stamped_to_msg,
    twist_from_msg,
    twist_stamped_to_msg,
    vector3_from_msg,
)
from usm_msgs_py.node_tools import declare, run_node

from .collision_avoidance import (
    DEFAULT_CAPS,
    CaCommand,
    CaParams,
    CaPlanner,
    CapParams,
    GoalRejected,
    WholeBodyParams,
)
from .deadlock import DeadlockParams
from .obstacle_distance import ObstacleSet

NODE_NAME = "ca_planner"
GOAL_CAP = "cap_head"


class CaPlannerNode(LockstepNode):
    def __init__(self) -> None:
        super().__init__(NODE_NAME, status_events=("active_tasks", "goal_reached"))
        caps = declare(self, "caps", list(DEFAULT_CAPS),
                       "collision avoidance points with a CA task, in priority order (section "
                       "4.2.1; frames of the URDF)")
        r_o = declare(self, "r_o", 1.0, "default minimum desired obstacle distance R_o, m "
                      "(eq. 4.19)", 0.01, 20.0)
        k_ca = declare(self, "k_ca", 1.0, "default CA task gain K_CA, 1/s", 0.0, 50.0)
        cap_params = []
        for name in caps:
            cap_params.append(CapParams(
                name,
                declare(self, f"{name}.r_o", r_o, f"R_o of {name}, m (default: r_o)", 0.01, 20.0),
                declare(self, f"{name}.k_ca", k_ca, f"K_CA of {name}, 1/s (default: k_ca)",
                        0.0, 50.0)))
        goal_cap = next((c for c in cap_params if c.name == GOAL_CAP), None)
        self.params = CaParams(
            caps=tuple(cap_params),
            k_dir=declare(self, "k_dir", 1.0, "directional task gain K_dir, 1/s", 0.0, 50.0),
            max_linear_speed=declare(self, "max_linear_speed", 0.4,
                                     "cap of the end-effector approach speed and of the base "
                                     "linear speed reference, m/s", 0.01, 5.0),
            max_angular_speed=declare(self, "max_angular_speed", 0.5,
                                      "cap of the base angular speed reference, rad/s",
                                      0.01, 5.0),
            goal_tolerance=declare(self, "goal_tolerance", 0.2,
                                   "goal reached when the end-effector is this close, m",
                                   0.001, 10.0),
            goal_clearance=goal_cap.r_o if goal_cap is not None else r_o,
            ca_per_part=declare(self, "ca_per_part", False,
                                "one CA task per CAP and obstacle part instead of one per CAP "
                                "to the closest point (extension for concave corners; "
                                "usm_guidance.ca_planner)"),
            method=declare(self, "ca_method", "caps",
                           "caps: the thesis's CA tasks on the CAPs (section 4.2.1); whole_body: "
                           "set-based clearance of every link capsule and the joint limits, "
                           "with deadlock escape (usm_guidance.whole_body)"),
            whole_body=WholeBodyParams(
                d_min=declare(self, "d_min", 0.15, "whole_body: minimum link clearance, skin to "
                              "obstacle surface, m", 0.0, 10.0),
                k_clearance=declare(self, "k_clearance", 1.0,
                                    "whole_body: gain of the clearance set tasks, 1/s", 0.01, 50.0),
                influence=declare(self, "influence", 1.5, "whole_body: links farther than this "
                                  "from an obstacle part get no clearance task, m", 0.01, 20.0),
                joint_margin=declare(self, "joint_margin", 0.05, "whole_body: joint-limit set "
                                     "tasks keep the joints this far inside their limits, rad",
                                     0.0, 1.0),
                k_joint_limit=declare(self, "k_joint_limit", 2.0,
                                      "whole_body: gain of the joint-limit set tasks, 1/s",
                                      0.01, 50.0),
                posture_gain=declare(self, "posture_gain", 0.2, "whole_body: gain of the lowest "
                                     "task, joints back to straight, 1/s", 0.0, 10.0),
                k_follow_joints=declare(self, "k_follow_joints", 2.0, "follow_guidance: gain "
                                        "towards the configuration controller's joint "
                                        "references, 1/s", 0.0, 50.0),
                follow_acceleration=declare(self, "follow_acceleration", 0.5, "follow_guidance: "
                                            "limit on the change of the base twist reference, "
                                            "m/s^2 and rad/s^2 per component; 0: none",
                                            0.0, 100.0),
                deadlock=DeadlockParams(
                    window=declare(self, "deadlock_window", 15.0, "whole_body: a deadlock is "
                                   "this long with clearance tasks active and no progress, s",
                                   1.0, 600.0),
                    min_progress=declare(self, "deadlock_min_progress", 0.3,
                                         "whole_body: progress towards the target that is not a "
                                         "deadlock, m", 0.01, 10.0),
                    clearance=declare(self, "detour_clearance", 0.6, "whole_body: free radius "
                                      "around the detour roadmap's nodes and edges, m",
                                      0.05, 10.0))))
        self.follow_guidance = declare(
            self, "follow_guidance", False,
            "path following among obstacles: filter the guidance's commands on "
            f"{contract.NOMINAL_CMD_VEL} and {contract.NOMINAL_JOINT_CMD} through the "
            "whole-body clearance (CaPlanner.follow) instead of steering to a goal")
        self.wait_for_goal = declare(
            self, "wait_for_goal", False,
            "do not answer the first state before a goal has been received and judged "
            "(batch runs: the lockstep simulator does not start before the goal is in)")
        self.goal_judged = False
        self.planner: CaPlanner | None = None
        self.obstacles: ObstacleSet | None = None
        self.pending_goal: np.ndarray | None = None
        self.last_stamp: int | None = None
        self.pub_cmd_vel = None
        self.pub_joint_cmd = None
        self.create_subscription(MarkerArray, contract.OBSTACLES, self.on_obstacles,
                                 contract.LATCHED_QOS)
        self.create_subscription(PointStamped, contract.GOAL, self.on_goal, contract.LATCHED_QOS)
        self.pub_goal_active = self.create_publisher(PointStamped, contract.GOAL_ACTIVE,
                                                     contract.LATCHED_QOS)
        inputs = [Input("joint_states", JointState, contract.JOINT_STATES, contract.STATE_QOS),
                  Input("odom", Odometry, contract.ODOM, contract.STATE_QOS)]
        if self.follow_guidance:
            inputs += [Input("cmd_vel", TwistStamped, contract.NOMINAL_CMD_VEL,
                             contract.COMMAND_QOS),
                       Input("joint_cmd", JointState, contract.NOMINAL_JOINT_CMD,
                             contract.COMMAND_QOS)]
        self.subscribe_inputs(inputs, trigger="joint_cmd" if self.follow_guidance else "odom")

    # -- latched inputs -------------------------------------------------------------
    def on_model(self, kin: UsmKinematics, urdf: str) -> None:
        known = [c for c in self.params.caps if c.name in kin.frame_names]
        unknown = [c.name for c in self.params.caps if c.name not in kin.frame_names]
        if unknown:
            self.get_logger().error(f"caps {unknown} are not frames of the robot (CAPs: "
                                    f"{kin.cap_names}); planning without them")
            self.params = dataclasses.replace(self.params, caps=tuple(known))
        self.planner = CaPlanner(kin, self.params)
        self.pub_cmd_vel = self.create_publisher(TwistStamped, contract.CMD_VEL,
                                                 contract.COMMAND_QOS)
        self.pub_joint_cmd = self.create_publisher(JointState, contract.JOINT_CMD,
                                                   contract.COMMAND_QOS)
        caps = ", ".join(f"{c.name} (R_o {c.r_o:g} m, K_CA {c.k_ca:g})" for c in self.params.caps)
        self.get_logger().info(f"model: {kin.n_joints} joints; CA tasks: {caps}; K_dir "
                               f"{self.params.k_dir:g}; speed caps {self.params.max_linear_speed:g}"
                               f" m/s, {self.params.max_angular_speed:g} rad/s")
        self._apply_latched()

    def on_obstacles(self, msg: MarkerArray) -> None:
        try:
            self.obstacles = ObstacleSet(obstacles_from_markers(msg))
        except ValueError as exc:
            self.get_logger().warning(f"obstacles ignored: {exc}", throttle_duration_sec=1.0)
            return
        self.get_logger().info(f"{len(self.obstacles)} obstacle(s)")
        self._apply_latched()

    def on_goal(self, msg: PointStamped) -> None:
        goal = vector3_from_msg(msg.point)
        if msg.header.frame_id not in ("", contract.WORLD_FRAME):
            self.get_logger().error(f"goal rejected: frame {msg.header.frame_id!r} is not "
                                    f"{contract.WORLD_FRAME!r}")
            self.goal_judged = True
            return
        if not finite(goal):
            self.get_logger().error(f"goal rejected: not finite: {goal.tolist()}")
            self.goal_judged = True
            return
        self.pending_goal = goal
        self._apply_latched()

    def _apply_latched(self) -> None:
        """Hand the obstacles and a pending goal to the planner once both it and they exist."""
        if self.planner is None or self.obstacles is None:
            return
        if self.planner.obstacles is not self.obstacles:
            try:
                self.planner.set_obstacles(self.obstacles)
            except GoalRejected as exc:
                self.get_logger().error(f"{exc}; holding still")
        if self.pending_goal is None:
            return
        goal, self.pending_goal = self.pending_goal, None
        self.goal_judged = True
        try:
            self.planner.set_goal(goal)
        except GoalRejected as exc:
            kept = ("keeping the previous goal " + str(self.planner.goal.round(3).tolist())
                    if self.planner.goal is not None else "no goal: holding still")
            self.get_logger().error(f"goal rejected: {exc}; {kept}")
            return
        self.pub_goal_active.publish(point_stamped_to_msg(self.get_clock().now().nanoseconds,
                                                          self.planner.goal))
        self.get_logger().info(f"goal accepted: {goal.round(3).tolist()}")

    # -- lockstep state ---------------------------------------------------------------
    def ready(self) -> bool:
        return (self.planner is not None and self.obstacles is not None
                and (self.follow_guidance or not self.wait_for_goal or self.goal_judged))

    def on_tick(self, stamp: int, inputs: dict[str, Any]) -> None:
        kin = self.planner.kin
        try:
            q = joint_state_ordered(inputs["joint_states"], kin.joint_names)
        except ValueError as exc:
            self.get_logger().warning(f"joint_states ignored: {exc}", throttle_duration_sec=1.0)
            self._hold(stamp, f"joint_states ignored: {exc}")
            return
        position, quat, _ = odometry_from_msg(inputs["odom"])
        if not finite(position, quat) or np.linalg.norm(quat) < 1e-9:
            self.get_logger().warning("non-finite odometry ignored", throttle_duration_sec=1.0)
            self._hold(stamp, "non-finite odometry ignored")
            return
        dt = 0.0 if self.last_stamp is None else (stamp - self.last_stamp) * 1e-9
        self.last_stamp = stamp
        try:
            if self.follow_guidance:
                cmd = self.planner.follow(position, quat, q, *self._nominal(inputs), dt)
            else:
                cmd = self.planner.step(position, quat, q, dt)
        except ValueError as exc:          # numpy's LinAlgError included
            self.get_logger().warning(f"planning step failed: {exc}; holding still",
                                      throttle_duration_sec=1.0)
            self._hold(stamp, f"planning step failed: {exc}")
            return
        self.send(stamp,
                  (self.pub_cmd_vel, twist_stamped_to_msg(stamp, cmd.twist, contract.BASE_FRAME)),
                  (self.pub_joint_cmd, joint_state_to_msg(stamp, kin.joint_names,
                                                          position=cmd.q_ref,
                                                          velocity=cmd.qdot_ref)),
                  self._status(stamp, cmd))

    def _nominal(self, inputs: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The guidance's base twist and joint references (ValueError when unusable)."""
        names = self.planner.kin.joint_names
        twist = twist_from_msg(inputs["cmd_vel"].twist)
        if not finite(twist):
            raise ValueError("non-finite nominal cmd_vel")
        msg = inputs["joint_cmd"]
        return (twist, joint_state_ordered(msg, names),
                joint_state_ordered(msg, names, "velocity") if len(msg.velocity)
                else np.zeros(len(names)))

    def _hold(self, stamp: int, why: str) -> None:
        """Answer the tick anyway (the lockstep simulator waits for it): base at
        rest, joints at their last references (zero before the first); status WARN
        saying ``why``."""
        kin = self.planner.kin
        held = self.planner.q_ref
        self.send(stamp,
                  (self.pub_cmd_vel, twist_stamped_to_msg(stamp, np.zeros(6), contract.BASE_FRAME)),
                  (self.pub_joint_cmd, joint_state_to_msg(
                      stamp, kin.joint_names, position=np.zeros(kin.n_joints) if held is None
                      else held, velocity=np.zeros(kin.n_joints))),
                  self.status(stamp, {"goal_reached": "false"}, f"holding still: {why}",
                              DiagnosticStatus.WARN))

    def _status(self, stamp: int, cmd: CaCommand) -> tuple[Publisher, DiagnosticArray] | None:
        if self.follow_guidance:
            message = "filtering the path-following commands"
        elif self.planner.goal is None:
            message = "no goal: holding still"
        elif cmd.goal_reached:
            message = "goal reached"
        else:
            message = "moving to the goal"
        values = {"active_tasks": ",".join(cmd.active_tasks)}
        values |= {f"distance/{name}": f"{state.distance:.6f}" for name, state in cmd.caps.items()}
        values |= {f"r_o/{cap.name}": f"{cap.r_o:g}" for cap in self.params.caps}
        values |= {"distance_to_goal": f"{cmd.distance_to_goal:.6f}",
                   "goal_reached": str(cmd.goal_reached).lower(),
                   "speed_scale": f"{cmd.speed_scale:.6f}"}
        if self.params.method == "whole_body" or self.follow_guidance:
            values |= {"body_distance": f"{cmd.body_distance:.6f}", "deadlocks": str(cmd.deadlocks),
                       "escapes": str(cmd.escapes)}
            if cmd.target is not None:
                values["target"] = ",".join(f"{x:.6f}" for x in cmd.target)
        if self.planner.goal is not None:
            values["goal"] = ",".join(f"{x:.6f}" for x in self.planner.goal)
        return self.status(stamp, values, message)


def main() -> int:
    return run_node(CaPlannerNode)
