"""Path following nodes over DDS, and the whole node graph in lockstep.

``test_wlos_node_*``: the ``wlos_guidance`` process alone, driven by odometry
published here (one output per stamp, zero command without a path, path
replacement and rejection).

The graph tests run every node as its own process.

A two-segment 3D path (a 26-degree turn that also descends 4 m), run by the
scenario runner twice: configuration controller enabled and disabled. Each run
records a bag and writes metrics; from the bag we check that the base converges
to the path (cross-track error under 5 cm at the end) and that the joints bend
during the turn only when the configuration controller is enabled.
"""
import json
import subprocess
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry, Path

from conftest import VENV_BIN, InProcessProbe
from usm_guidance.analysis.reader import read_run
from usm_msgs_py import contract
from usm_msgs_py.convert import odometry_to_msg, path_to_msg, time_from_msg, twist_from_msg, vector3_from_msg

WAYPOINTS = np.array([[-3.0, 0.0, -5.0], [10.0, 0.0, -5.0], [35.0, 12.0, -9.0]])
DURATION = 75.0            # s simulated (the turn is at about 20 s)
SCENARIO = {
    "name": "two_segment_test",
    "mode": "path_following",
    "duration": DURATION,
    "initial": {"position": [0.0, 1.0, -5.0], "rpy": [0.0, 0.0, 0.0]},
    "path": {"waypoints": WAYPOINTS.tolist(), "speed": 0.5},
    "params": {"wlos_guidance": {"look_ahead": 3.0, "wait_for_path": True},
               "configuration_controller": {"curve_factor": 0.3, "k_ik": 0.5},
               "dynamic_controller": {"kp": [2.0, 2.0, 2.0, 1.0, 1.0, 1.0],
                                      "ki": [1.5, 1.5, 1.5, 0.6, 0.6, 0.6]}},
}


def cross_track(p: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest of the two segments."""
    out = np.full(len(p), np.inf)
    for a, b in zip(WAYPOINTS[:-1], WAYPOINTS[1:]):
        n = (b - a) / np.linalg.norm(b - a)
        s = np.clip((p - a) @ n, 0.0, np.linalg.norm(b - a))
        out = np.minimum(out, np.linalg.norm(p - (a + s[:, None] * n), axis=1))
    return out


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenario") / "two_segment_test.yaml"
    path.write_text(yaml.safe_dump(SCENARIO))
    return path


@pytest.mark.parametrize("enabled", [True, False], ids=["cc_enabled", "cc_disabled"])
def test_two_segment_path_in_lockstep(ros_env, tmp_path, scenario_file, enabled):
    out = tmp_path / "run"
    proc = subprocess.run(
        [str(VENV_BIN / "usm_run_scenario"), str(scenario_file), "--out", str(out),
         "--set", f"configuration_controller.enabled={str(enabled).lower()}"],
        env=ros_env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["path_deviation_integral"] > 0.0
    run = read_run(out / "bag")
    assert run.waypoints is not None and np.allclose(run.waypoints, WAYPOINTS)
    t, p = run.odom_t, run.base_position
    assert t[-1] >= DURATION - 1.0                       # the run went the whole way
    err = cross_track(p)
    assert err[0] > 0.9                                  # it started 1 m off the path
    final = err[t > t[-1] - 5.0]
    assert final.max() < 0.05, f"cross-track error over the last 5 s: {final.max():.3f} m"
    # the base went round the turn onto the second segment
    assert p[-1, 0] > 15.0 and p[-1, 2] < -5.5

    joints = run.joints
    q = np.abs(joints.values)
    turn = (joints.t > 12.0) & (joints.t < 40.0)
    if enabled:
        assert q[turn].max() > 0.05, f"joints did not bend in the turn: max {q[turn].max():.4f}"
    else:
        # references are zero; what is left is the servos' compliance under the flow
        assert q.max() < 0.02, f"joints moved with the CC disabled: max {q.max():.4f}"


class _Probe(InProcessProbe):
    """In-process publisher of odometry/path and collector of the WLOS outputs."""

    def __init__(self) -> None:
        super().__init__("wlos_probe")
        self.cmd: dict[int, np.ndarray] = {}
        self.los: dict[int, np.ndarray] = {}
        self.status: dict[int, dict[str, str]] = {}
        self.pub_odom = self.node.create_publisher(Odometry, contract.ODOM, contract.STATE_QOS)
        self.pub_path = self.node.create_publisher(Path, contract.PATH, contract.LATCHED_QOS)
        self.node.create_subscription(
            TwistStamped, contract.CMD_VEL,
            lambda m: self.cmd.__setitem__(time_from_msg(m.header.stamp), twist_from_msg(m.twist)),
            contract.COMMAND_QOS)
        self.node.create_subscription(
            Vector3Stamped, contract.LOS,
            lambda m: self.los.__setitem__(time_from_msg(m.header.stamp), vector3_from_msg(m.vector)),
            contract.STATE_QOS)
        self.node.create_subscription(DiagnosticArray, contract.STATUS, self._on_status,
                                      contract.STATUS_QOS)

    def _on_status(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == contract.WLOS_NODE:
                self.status[time_from_msg(msg.header.stamp)] = {kv.key: kv.value for kv in st.values}

    def tick(self, stamp: int, position) -> None:
        odom = odometry_to_msg(stamp, position, [0.0, 0.0, 0.0, 1.0], np.zeros(6))
        assert self.until_answered(lambda: self.pub_odom.publish(odom),
                                   lambda: stamp in self.cmd and stamp in self.los
                                   and stamp in self.status), f"no output for stamp {stamp}"


def test_wlos_node_outputs_every_tick_and_handles_paths(nodes):
    proc = nodes.start("wlos_guidance", "--ros-args", "-p", "status_period:=0.0", "-p", "surge_speed:=0.4",
                       "-p", "look_ahead:=3.0", name="wlos")
    probe = _Probe()
    try:
        assert probe.spin_until(lambda: probe.pub_odom.get_subscription_count() > 0
                                and probe.node.count_publishers(contract.CMD_VEL) > 0)
        # no path: zero command and a straight-ahead LOS vector, one output per stamp
        probe.tick(1_000_000, [0.0, 0.0, 0.0])
        np.testing.assert_allclose(probe.cmd[1_000_000], 0.0)
        np.testing.assert_allclose(probe.los[1_000_000], [3.0, 0.0, 0.0])
        assert probe.status[1_000_000]["path_complete"] == "false"
        # a path with a repeated waypoint (a 0 m segment) is refused: still no path
        probe.pub_path.publish(path_to_msg(0, np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                                                        [10.0, 0.0, 0.0]])))
        probe.settle(1.0)
        probe.tick(1_500_000, [0.0, 0.0, 0.0])
        np.testing.assert_allclose(probe.cmd[1_500_000], 0.0)
        probe.pub_path.publish(path_to_msg(0, np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])))
        probe.settle(1.0)                                    # let the latched path arrive
        probe.tick(2_000_000, [1.0, 2.0, 0.0])
        np.testing.assert_allclose(probe.cmd[2_000_000][:3], [0.4, 0.0, 0.0])
        assert probe.cmd[2_000_000][5] < 0.0                 # path on the right: turn right
        np.testing.assert_allclose(probe.los[2_000_000], [3.0, -2.0, 0.0], atol=1e-9)
        assert probe.status[2_000_000]["waypoints"] == "2"
        assert float(probe.status[2_000_000]["cross_track_error"]) == pytest.approx(2.0)
        # an unusable path (NaN) is rejected, the previous one kept
        probe.pub_path.publish(path_to_msg(0, np.array([[0.0, 0.0, 0.0], [np.nan, 1.0, 0.0]])))
        probe.settle(1.0)
        probe.tick(3_000_000, [1.0, 2.0, 0.0])
        np.testing.assert_allclose(probe.los[3_000_000], [3.0, -2.0, 0.0], atol=1e-9)
        # a new valid path replaces the old one mid-run: a dive straight down
        probe.pub_path.publish(path_to_msg(0, np.array([[1.0, 2.0, 0.0], [1.0, 2.0, -10.0]])))
        probe.settle(1.0)
        probe.tick(4_000_000, [1.0, 2.0, 0.0])
        np.testing.assert_allclose(probe.los[4_000_000], [0.0, 0.0, -3.0], atol=1e-9)
        assert probe.cmd[4_000_000][4] > 0.0                 # nose down (FLU pitch positive)
        # a stamp already processed is not computed again: re-sent (the simulator's
        # startup), it is answered with the same outputs, whatever the new pose says
        los_before = probe.los.pop(4_000_000)
        probe.pub_odom.publish(odometry_to_msg(4_000_000, [5.0, 5.0, 5.0], [0.0, 0.0, 0.0, 1.0],
                                               np.zeros(6)))
        assert probe.spin_until(lambda: 4_000_000 in probe.los)
        np.testing.assert_allclose(probe.los[4_000_000], los_before)
        # an older stamp gets no answer
        probe.los.pop(3_000_000)
        probe.pub_odom.publish(odometry_to_msg(3_000_000, [5.0, 5.0, 5.0], [0.0, 0.0, 0.0, 1.0],
                                               np.zeros(6)))
        probe.settle(0.5)
        assert 3_000_000 not in probe.los
        # an empty path stops the robot: station keeping where it is, heading kept
        probe.pub_path.publish(path_to_msg(0, np.zeros((0, 3))))
        probe.settle(1.0)
        probe.tick(5_000_000, [1.0, 2.0, -4.0])
        probe.tick(6_000_000, [1.5, 2.0, -4.0])              # pushed 0.5 m forward
        assert probe.status[5_000_000]["holding"] == "true"
        np.testing.assert_allclose(probe.cmd[5_000_000], 0.0, atol=1e-12)
        assert probe.cmd[6_000_000][0] == pytest.approx(-0.3 * 0.5)   # back, K_hold 0.3
    finally:
        probe.close()
    assert proc.proc.poll() is None                               # still running
    log = (nodes.log_dir / "wlos.log").read_text()
    assert "segment 0 (waypoint 0 to 1) is 0 m long" in log and "not finite" in log
    assert "empty path: stopping" in log


def test_wlos_node_waits_for_the_path_when_asked(nodes):
    nodes.start("wlos_guidance", "--ros-args", "-p", "wait_for_path:=true", name="wlos_wait")
    probe = _Probe()
    try:
        assert probe.spin_until(lambda: probe.pub_odom.get_subscription_count() > 0)
        stamp = 1_000_000
        probe.pub_odom.publish(odometry_to_msg(stamp, [0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                                               np.zeros(6)))
        probe.settle(1.0)
        assert stamp not in probe.cmd                        # no path yet: no answer
        probe.pub_path.publish(path_to_msg(0, np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])))
        probe.settle(1.0)
        probe.tick(stamp, [0.0, 1.0, 0.0])                   # the re-sent t_0 is answered
        np.testing.assert_allclose(probe.los[stamp], [3.0, -1.0, 0.0], atol=1e-9)
    finally:
        probe.close()


@pytest.mark.parametrize("enabled", [True, False], ids=["enabled", "disabled"])
def test_configuration_controller_node_one_command_per_stamp(nodes, enabled):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from usm_msgs_py.convert import header, joint_state_to_msg, vector3_to_msg
    from usm_sim.description import load_description
    from usm_sim.urdf import to_urdf

    proc = nodes.start("configuration_controller", "--ros-args", "-p", "status_period:=0.0",
                       "-p", f"enabled:={str(enabled).lower()}", name="cc")
    probe = InProcessProbe("cc_probe")
    node, executor = probe.node, probe.executor
    cmds: dict[int, JointState] = {}
    try:
        node.create_publisher(String, contract.ROBOT_DESCRIPTION, contract.LATCHED_QOS).publish(
            String(data=to_urdf(load_description())))
        pubs = {"los": node.create_publisher(Vector3Stamped, contract.LOS, contract.STATE_QOS),
                "joints": node.create_publisher(JointState, contract.JOINT_STATES,
                                                contract.STATE_QOS),
                "odom": node.create_publisher(Odometry, contract.ODOM, contract.STATE_QOS)}
        node.create_subscription(JointState, contract.JOINT_CMD,
                                 lambda m: cmds.__setitem__(time_from_msg(m.header.stamp), m),
                                 contract.COMMAND_QOS)
        deadline = time.monotonic() + 20.0
        while node.count_publishers(contract.JOINT_CMD) == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)        # publisher appears with the model
        assert node.count_publishers(contract.JOINT_CMD) == 1
        names = [f"joint_{i}" for i in range(1, 9)]
        q = np.zeros(8)
        period = 50_000_000
        for k in range(1, 41):
            stamp = k * period
            # inputs in the order the graph produces them: state first, LOS last
            pubs["joints"].publish(joint_state_to_msg(stamp, names[::-1], position=q[::-1]))
            pubs["odom"].publish(odometry_to_msg(stamp, [0.0, 0.0, -5.0], [0.0, 0.0, 0.0, 1.0],
                                                 np.zeros(6)))
            pubs["los"].publish(Vector3Stamped(header=header(stamp, contract.BASE_FRAME),
                                               vector=vector3_to_msg([1.0, 3.0, 0.0])))
            deadline = time.monotonic() + 10.0
            while stamp not in cmds and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            assert stamp in cmds, f"no joint command for stamp {stamp}"
            msg = cmds[stamp]
            assert list(msg.name) == names
            q = np.array(msg.position)                   # ideal servos: the joints follow
        assert len(cmds) == 40                           # exactly one command per stamp
        if enabled:
            assert np.max(np.abs(q)) > 0.1               # bending towards the LOS (to the left)
            np.testing.assert_allclose(q[0::2], 0.0, atol=1e-6)   # planar: pitch joints stay
        else:
            np.testing.assert_allclose(q, 0.0)
            np.testing.assert_allclose(np.array(cmds[40 * period].velocity), 0.0)
    finally:
        probe.close()
    assert proc.proc.poll() is None


def test_paths_replaced_mid_run_and_an_empty_path_stop_the_robot(nodes, tmp_path):
    """A running lockstep graph (simulator, WLOS, dynamic controller, allocation as
    processes): path A, then path B mid-run, followed from its nearest segment;
    a NaN path is refused meanwhile; then an empty path: the robot stops and holds."""
    scenario = tmp_path / "open_water.yaml"
    scenario.write_text(yaml.safe_dump({
        "name": "open_water", "mode": "path_following", "duration": 600.0,
        "initial": {"position": [0.0, 0.0, -5.0]},
        "path": {"waypoints": [[0.0, 0.0, -5.0], [1.0, 0.0, -5.0]]}}))
    gains = ["-p", "kp:=[2.0, 2.0, 2.0, 1.0, 1.0, 1.0]", "-p", "ki:=[1.5, 1.5, 1.5, 0.6, 0.6, 0.6]"]
    nodes.start("thrust_allocation", "--ros-args", "-p", "use_sim_time:=true")
    nodes.start("dynamic_controller", "--ros-args", "-p", "use_sim_time:=true", *gains)
    wlos = nodes.start("wlos_guidance", "--ros-args", "-p", "use_sim_time:=true", "-p", "status_period:=0.0",
                       "-p", "wait_for_path:=true", name="wlos")
    probe = _Probe()
    path_a = np.array([[0.0, 0.0, -5.0], [60.0, 0.0, -5.0]])
    path_b = np.array([[-10.0, 10.0, -5.0], [0.0, 2.0, -5.0], [60.0, 2.0, -5.0]])
    positions: dict[int, np.ndarray] = {}
    probe.node.create_subscription(
        Odometry, contract.ODOM,
        lambda m: positions.__setitem__(time_from_msg(m.header.stamp),
                                        np.array(vector3_from_msg(m.pose.pose.position))),
        contract.STATE_QOS)
    try:
        probe.pub_path.publish(path_to_msg(0, path_a))
        sim = nodes.start("usm_sim", "--ros-args", "-p", f"scenario:={scenario}",
                          "-p", "expected_commands:=[/usm/thrust_cmd]", name="sim")

        def now() -> int:
            return max(positions, default=-1)

        def wlos_status(after: int) -> dict[str, str]:
            later = [s for s in probe.status if s >= after]
            return probe.status[max(later)] if later else {}

        assert probe.spin_until(lambda: now() >= 8_000_000_000, 120.0), now()
        assert wlos_status(0)["active_segment"] == "0"
        probe.pub_path.publish(path_to_msg(0, np.array([[0.0, 0.0, -5.0], [np.nan, 0.0, -5.0]])))
        probe.settle(0.5)
        switched = now()
        probe.pub_path.publish(path_to_msg(0, path_b))
        assert probe.spin_until(lambda: wlos_status(switched).get("waypoints") == "3", 60.0)
        assert wlos_status(switched)["active_segment"] == "1"      # the nearest one, not 0
        assert probe.spin_until(lambda: now() >= switched + 30_000_000_000, 120.0)
        y = positions[now()][1]
        assert abs(y - 2.0) < 0.3, f"not on path B (y = 2): y = {y:.3f}"
        stopped = now()
        probe.pub_path.publish(path_to_msg(0, np.zeros((0, 3))))
        assert probe.spin_until(lambda: wlos_status(stopped).get("holding") == "true", 60.0)
        held_from = now()
        assert probe.spin_until(lambda: now() >= held_from + 40_000_000_000, 180.0)
        last = [positions[s] for s in sorted(positions) if s >= now() - 5_000_000_000]
        drift = np.linalg.norm(np.diff(last, axis=0), axis=1).sum()
        assert drift < 0.05, f"still moving when held: {drift:.3f} m in the last 5 s"
        assert np.linalg.norm(last[-1] - positions[held_from]) < 3.0    # stopped nearby
        assert sim.proc.poll() is None and wlos.proc.poll() is None
    finally:
        probe.close()
    log = (nodes.log_dir / "wlos.log").read_text()
    assert "not finite" in log and "empty path: stopping" in log
