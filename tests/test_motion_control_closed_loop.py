"""Dynamic controller + thrust allocation in closed loop with the real simulator.

Processes: ``usm_sim`` (lockstep, waits for the first thrust command),
``dynamic_controller``, ``thrust_allocation``. This test plays the
guidance's part: an in-process node that answers every odometry stamp t_k
with a ``/usm/cmd_vel`` stamped t_k (a reference profile r(t_k)), exactly as
the WLOS node does, and records odometry, thrust commands and the
allocation's status.

The water current is set in the scenario; the joints are held straight (no
joint command publisher: the simulator holds the initial joint references).
"""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState

from conftest import InProcessProbe
from usm_motion_control.kinematics import UsmKinematics
from usm_msgs_py import contract
from usm_msgs_py.convert import (
    joint_state_ordered,
    odometry_from_msg,
    time_from_msg,
    twist_stamped_to_msg,
    wrench_from_msg,
)
from usm_sim.description import default_description_path, load_description
from usm_sim.urdf import to_urdf

NS = 1_000_000_000


def scenario_file(tmp_path, current, duration: float) -> str:
    scenario = {
        "name": "motion_control_test",
        "mode": "path_following",
        "duration": duration,
        "initial": {"position": [0.0, 0.0, -5.0], "rpy": [0.0, 0.0, 0.0],
                    "joints": [0.0] * 8},
        "path": {"waypoints": [[0.0, 0.0, -5.0], [20.0, 0.0, -5.0]], "speed": 0.5},
        "current": list(current),
    }
    path = tmp_path / "motion_control_test.yaml"
    path.write_text(yaml.safe_dump(scenario))
    return str(path)


class Guidance(InProcessProbe):
    """Answers each odometry stamp with a cmd_vel of the same stamp; records the run."""

    def __init__(self, reference: Callable[[float], np.ndarray]) -> None:
        self.reference = reference
        super().__init__("test_guidance")
        self.t: list[float] = []
        self.position: list[np.ndarray] = []
        self.rpy: list[np.ndarray] = []
        self.twist: list[np.ndarray] = []
        self.thrust: dict[int, np.ndarray] = {}
        self.achievable: dict[int, bool] = {}
        self.wrench: dict[int, np.ndarray] = {}
        self.joints: dict[int, JointState] = {}
        self.pub = self.node.create_publisher(TwistStamped, contract.CMD_VEL, contract.COMMAND_QOS)
        self.node.create_subscription(Odometry, contract.ODOM, self.on_odom, contract.STATE_QOS)
        self.node.create_subscription(
            JointState, contract.THRUST_CMD,
            lambda m: self.thrust.__setitem__(time_from_msg(m.header.stamp), np.array(m.effort)),
            contract.COMMAND_QOS)
        self.node.create_subscription(
            WrenchStamped, contract.WRENCH_CMD,
            lambda m: self.wrench.__setitem__(time_from_msg(m.header.stamp), wrench_from_msg(m.wrench)),
            contract.COMMAND_QOS)
        self.node.create_subscription(
            JointState, contract.JOINT_STATES,
            lambda m: self.joints.__setitem__(time_from_msg(m.header.stamp), m), contract.STATE_QOS)
        self.node.create_subscription(DiagnosticArray, contract.STATUS, self.on_status,
                                      contract.STATUS_QOS)
        self._last = -1

    def on_odom(self, msg: Odometry) -> None:
        # The lockstep simulator holds t_0 until the first thrust command, so answering
        # only once this node sees the controllers' publishers loses none of their
        # messages to a late match (on a loaded machine the first seconds went missing).
        if not all(self.node.count_publishers(topic) for topic in
                   (contract.THRUST_CMD, contract.WRENCH_CMD, contract.STATUS)):
            return
        stamp = time_from_msg(msg.header.stamp)
        t = stamp / NS
        if stamp > self._last:
            self._last = stamp
            position, quat, twist = odometry_from_msg(msg)
            self.t.append(t)
            self.position.append(position)
            self.rpy.append(Rotation.from_quat(quat).as_euler("xyz"))
            self.twist.append(twist)
        # answer a re-published t_0 state as well (the first answer may have gone out
        # before the controller subscribed); the controller uses each stamp once
        self.pub.publish(twist_stamped_to_msg(stamp, self.reference(t)))

    def on_status(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == contract.THRUST_ALLOCATION_NODE:
                values = {kv.key: kv.value for kv in st.values}
                self.achievable[time_from_msg(msg.header.stamp)] = values["achievable"] == "true"

    def run_until(self, t_end: float, wall_timeout: float) -> None:
        deadline = time.monotonic() + wall_timeout
        while (not self.t or self.t[-1] < t_end) and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        assert self.t and self.t[-1] >= t_end, (
            f"simulation reached t={self.t[-1] if self.t else None} s of {t_end} s")

    def arrays(self):
        return (np.array(self.t), np.array(self.position), np.array(self.rpy),
                np.array(self.twist))


def run(nodes, tmp_path, reference, current, duration: float,
        controller_params: tuple[str, ...] = ()) -> Guidance:
    guidance = Guidance(reference)
    extra = [arg for p in controller_params for arg in ("-p", p)]
    nodes.start("dynamic_controller", "--ros-args", "-p", "use_sim_time:=true", *extra)
    nodes.start("thrust_allocation", "--ros-args", "-p", "use_sim_time:=true",
                "-p", "status_period:=0.0")
    nodes.start("usm_sim", "--ros-args",
                "-p", f"scenario:={scenario_file(tmp_path, current, duration + 1.0)}",
                "-p", f"expected_commands:=['{contract.THRUST_CMD}']",
                "-p", "lockstep_timeout:=10.0")
    try:
        guidance.run_until(duration, wall_timeout=150.0)
    except BaseException:
        guidance.close()
        raise
    return guidance


def test_station_keeping_in_a_current(nodes, tmp_path):
    """Zero velocity reference in a 0.1 m/s cross current: the base stays within 5 cm for 30 s."""
    g = run(nodes, tmp_path, lambda t: np.zeros(6), current=(0.0, 0.1, 0.0), duration=30.0)
    try:
        t, p, rpy, _ = g.arrays()
        drift = np.linalg.norm(p - p[0], axis=1)
        print(f"station keeping: max drift {drift.max():.4f} m, final {drift[-1]:.4f} m, "
              f"max |rpy| {np.abs(rpy).max(axis=0)}")
        assert t[-1] >= 30.0
        assert drift.max() < 0.05
        # the current really pushes: the thrusters work against it (not a free float)
        stamps = sorted(g.thrust)
        late = np.array([g.thrust[s] for s in stamps if s > 10 * NS])
        assert np.abs(late).sum(axis=1).mean() > 0.5
    finally:
        g.close()


SURGE = 1.0        # m/s: K_P e M = 2 x 1.0 x 71.5 kg = 143 N, beyond the two 40 N surge pods
STEP_AT = 1.0


def test_surge_step_settles(nodes, tmp_path):
    """A 1 m/s surge step at t = 1 s from rest: within 10 % in under 15 s, limits respected
    (the step saturates the surge thrusters; the dynamic controller clips its wrench to what
    they can give, so the allocation reaches it exactly)."""
    g = run(nodes, tmp_path, lambda t: np.array([SURGE if t >= STEP_AT else 0.0, 0, 0, 0, 0, 0]),
            current=(0.0, 0.0, 0.0), duration=STEP_AT + 16.0)
    try:
        t, p, rpy, v = g.arrays()
        u = v[:, 0]
        outside = np.nonzero(np.abs(u - SURGE) > 0.1 * SURGE)[0]
        settle = t[outside[-1] + 1] - STEP_AT
        print(f"surge: settled (10 %) {settle:.2f} s after the step, u(end) {u[-1]:.4f} m/s, "
              f"max u {u.max():.4f}")
        assert outside[-1] + 1 < len(t) and settle < 15.0
        assert abs(u[-1] - SURGE) < 0.02
        thrust = np.array(list(g.thrust.values()))
        assert np.all(np.abs(thrust) <= 40.0 + 1e-9)
        assert np.any(np.abs(thrust) >= 40.0 - 1e-6)      # the step (K_P and dV_ref/dt) saturates
        assert np.abs(v[t > STEP_AT + 10.0, 1:]).max() < 0.05   # no sway/heave/rates to speak of
        # where the allocation reported the wrench achievable, T(q) u reproduces it
        kin = UsmKinematics(to_urdf(load_description(default_description_path())))
        checked = 0
        for stamp, ok in g.achievable.items():
            if ok and stamp in g.wrench and stamp in g.thrust and stamp in g.joints:
                kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]),
                           joint_state_ordered(g.joints[stamp], kin.joint_names))
                np.testing.assert_allclose(kin.thruster_matrix() @ g.thrust[stamp], g.wrench[stamp],
                                           atol=1e-6)
                checked += 1
        assert checked > 200
    finally:
        g.close()


YAW_RATE = 0.2


def test_yaw_rate_step_is_tracked(nodes, tmp_path):
    """A 0.2 rad/s yaw-rate step: tracked within 10 % after 10 s, other axes near zero."""
    g = run(nodes, tmp_path, lambda t: np.array([0, 0, 0, 0, 0, YAW_RATE]), current=(0.0, 0.0, 0.0),
            duration=15.0)
    try:
        t, p, rpy, v = g.arrays()
        r = v[:, 5]
        late = t > 10.0
        inside = np.nonzero(np.abs(r - YAW_RATE) > 0.1 * YAW_RATE)[0]
        print(f"yaw rate: within 10 % from {t[inside[-1] + 1]:.2f} s, after 10 s mean {r[late].mean():.4f}, "
              f"range [{r[late].min():.4f}, {r[late].max():.4f}]")
        assert np.all(np.abs(r[late] - YAW_RATE) < 0.1 * YAW_RATE)
        assert np.abs(v[late, :3]).max() < 0.05 and np.abs(v[late, 3:5]).max() < 0.05
    finally:
        g.close()
