"""ROS 2 node ``wlos_guidance``: 3D WLOS guidance (thesis section 4.1.1).

Subscribes ``/usm/path`` (nav_msgs/Path, transient-local, waypoints in
``world``) and ``/usm/odom``. For every odometry message (one per lockstep
tick) it publishes, stamped with the odometry's stamp:

* ``/usm/cmd_vel`` (TwistStamped, ``base_link``): [u_r, 0, 0, p_r, q_r, r_r] of
  eq. 4.6; all zero while there is no path;
* ``/usm/los`` (Vector3Stamped, frame ``base_link``): the LOS vector v of
  eq. 4.2 in base axes, as the configuration controller needs it (eqs.
  4.7-4.9); without a path it is ``look_ahead * e1`` (straight ahead: no bending);
* ``/usm/status``: active_segment, cross_track_error (while holding: the
  distance to the held point), along_track, path_complete, holding,
  integral (ILOS), waypoints; one per ``status_period`` of simulated time, and
  on the tick that ``path_complete``, ``holding`` or ``active_segment`` changes
  (:class:`~usm_msgs_py.status_rate.StatusRate`).

With ``wait_for_path`` (scenario runs) no odometry is answered before the
first valid path: the simulator's start-up holds t_0 until then, so a run does
not depend on whether the latched path or the first state arrived first.

A new path replaces the old one at once and is followed from its segment
nearest the base; a path with no poses stops the robot where it is (station
keeping). A path with a NaN or inf, a single pose, all poses equal or a
segment shorter than 1 mm is rejected with an error log naming the reason,
and the previous path is kept. At the end of a path the base holds station at
the last waypoint (``end_behaviour: hold``) or follows the last segment's
extension (``continue``). ``integral_gain`` > 0 turns on integral LOS against
currents (:mod:`usm_guidance.wlos`).
"""
from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.publisher import Publisher
from scipy.spatial.transform import Rotation

from usm_msgs_py import contract
from usm_msgs_py.convert import (
    finite,
    header,
    odometry_from_msg,
    path_from_msg,
    path_to_msg,
    status_array,
    time_from_msg,
    twist_stamped_to_msg,
    vector3_to_msg,
)
from usm_msgs_py.lockstep import AnswerCache
from usm_msgs_py.node_tools import declare, run_node
from usm_msgs_py.status_rate import StatusRate

from .wlos import PathError, WlosGuidance, WlosOutput, WlosParams

NODE_NAME = contract.WLOS_NODE


class WlosNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        params = dict(
            look_ahead=declare(self, "look_ahead", 3.0, "LOS look-ahead distance Delta, m "
                               "(eq. 4.2, Table 5.1)", 0.05, 100.0),
            surge_speed=declare(self, "surge_speed", 0.5, "constant surge reference u_r, m/s "
                                "(eq. 4.6); the runner sets it from scenario path.speed", 0.0, 5.0),
            attitude_gain=declare(self, "attitude_gain", 1.0, "K_att, 1/s: angular-rate "
                                  "references = K_att * rotation vector of R~ (eq. 4.5)", 0.0, 20.0),
            max_rate=declare(self, "max_rate", 0.5, "clamp of each angular-rate reference, "
                             "rad/s", 0.01, 10.0),
            acceptance_radius=declare(self, "acceptance_radius", 0.0, "switch to the next "
                                      "segment when the along-track coordinate is within this "
                                      "distance of the segment end (or the base is within it of "
                                      "the end waypoint), m", 0.0, 100.0),
            end_behaviour=declare(self, "end_behaviour", "hold", "at the end of the path: hold "
                                  "(station keeping at the last waypoint) or continue (follow "
                                  "the last segment's extension)"),
            hold_gain=declare(self, "hold_gain", 0.3, "K_hold of the station keeping, 1/s",
                              0.0, 10.0),
            integral_gain=declare(self, "integral_gain", 0.0, "sigma of integral LOS (Caharija "
                                  "et al. 2016) against currents; 0 = plain LOS", 0.0, 10.0),
            max_angular_acceleration=declare(
                self, "max_angular_acceleration", 0.0, "limit on the change of the roll, pitch "
                "and yaw rate references, rad/s^2 (a ramp instead of a step at a waypoint "
                "switch); 0: none (the thesis)", 0.0, 100.0))
        self.wait_for_path = declare(
            self, "wait_for_path", False, "answer no odometry until a first valid path has "
            "arrived (scenario runs: the simulator then holds t_0 until the path is known, so "
            "the start does not depend on discovery timing)")
        period = declare(self, "status_period", 0.5,
                         "s of simulated time between two /usm/status (0 = every tick); a "
                         "change of path_complete, holding or active_segment is always sent",
                         0.0, 3600.0)
        self.status_rate = StatusRate(int(round(period * 1e9)),
                                      ("path_complete", "holding", "active_segment"))
        try:
            params = WlosParams(**params)
            self.guidance = WlosGuidance(params)
        except ValueError as error:
            self.get_logger().fatal(str(error))
            raise SystemExit(2) from None
        self.look_ahead = params.look_ahead
        self.answer = AnswerCache()
        self.pub_cmd = self.create_publisher(TwistStamped, contract.CMD_VEL, contract.COMMAND_QOS)
        self.pub_los = self.create_publisher(Vector3Stamped, contract.LOS, contract.STATE_QOS)
        self.pub_path_active = self.create_publisher(Path, contract.PATH_ACTIVE,
                                                     contract.LATCHED_QOS)
        self.pub_status = self.create_publisher(DiagnosticArray, contract.STATUS,
                                                contract.STATUS_QOS)
        self.create_subscription(Path, contract.PATH, self.on_path, contract.LATCHED_QOS)
        self.create_subscription(Odometry, contract.ODOM, self.on_odom, contract.STATE_QOS)

    def on_path(self, msg: Path) -> None:
        waypoints = path_from_msg(msg)
        try:
            self.guidance.set_path(waypoints)
        except PathError as exc:
            kept = "keeping the previous path" if self.guidance.waypoints is not None else "no path"
            self.get_logger().error(f"rejected path of {len(waypoints)} waypoints: {exc}; {kept}")
            return
        active = np.zeros((0, 3)) if len(waypoints) == 0 else self.guidance.waypoints
        self.pub_path_active.publish(path_to_msg(self.get_clock().now().nanoseconds, active))
        if len(waypoints) == 0:
            self.get_logger().info("empty path: stopping, holding the base where it is")
            return
        self.get_logger().info(f"new path: {len(self.guidance.waypoints)} waypoints, "
                               f"{len(self.guidance.waypoints) - 1} segments")

    def on_odom(self, msg: Odometry) -> None:
        stamp = time_from_msg(msg.header.stamp)
        if self.answer.stamp is not None and stamp <= self.answer.stamp:
            self.answer.resend(stamp)          # each stamp is computed once
            return
        if self.wait_for_path and self.guidance.waypoints is None and not self.guidance.stopping:
            self.get_logger().info("waiting for a path on /usm/path before answering odometry",
                                   throttle_duration_sec=2.0)
            return
        position, quat, _ = odometry_from_msg(msg)
        if not finite(position, quat) or np.linalg.norm(quat) < 1e-9:
            self.get_logger().warning("odometry with a non-finite pose ignored",
                                      throttle_duration_sec=1.0)
            return
        out = self.guidance.update(position, Rotation.from_quat(quat), stamp * 1e-9)
        if out is None:
            cmd, los = np.zeros(6), np.array([self.look_ahead, 0.0, 0.0])
        else:
            cmd, los = out.cmd_vel, out.los_base
        self.answer.send(stamp, ((self.pub_cmd, twist_stamped_to_msg(stamp, cmd)),
                                 (self.pub_los, Vector3Stamped(header=header(stamp, contract.BASE_FRAME),
                                                               vector=vector3_to_msg(los))),
                                 self._status(stamp, out)))

    def _status(self, stamp: int, out: WlosOutput | None) -> tuple[Publisher, DiagnosticArray] | None:
        if out is None:
            values = {"path_complete": "false", "waypoints": "0"}
            level, message = DiagnosticStatus.WARN, "no path"
        else:
            waypoints = self.guidance.waypoints
            values = {"active_segment": str(out.active_segment),
                      "cross_track_error": f"{out.cross_track_error:.6f}",
                      "along_track": f"{out.along_track:.6f}",
                      "path_complete": str(out.path_complete).lower(),
                      "holding": str(out.holding).lower(),
                      "integral": " ".join(f"{x:.6f}" for x in out.integral),
                      "waypoints": str(0 if waypoints is None else len(waypoints))}
            level = DiagnosticStatus.OK
            if out.holding:
                message = "path complete: holding at the last waypoint" if out.path_complete \
                    else "stopped: holding"
            else:
                message = "path complete" if out.path_complete else "following"
        if not self.status_rate.due(stamp, level, message, values):
            return None
        return self.pub_status, status_array(NODE_NAME, stamp, values, message, level)


def main() -> int:
    return run_node(WlosNode)
