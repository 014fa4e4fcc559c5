"""usm_sim against a test client: real node process, real physics, own ROS domain.

The client (in-process rclpy, fresh Context per test) plays the controllers:
it answers every odometry message stamped t_k with commands stamped t_k, as
the lockstep protocol asks, or stops doing so to exercise the watchdog.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from conftest import InProcessProbe
from usm_msgs_py import contract as c
from usm_msgs_py.convert import joint_state_to_msg, odometry_from_msg, time_from_msg
from usm_msgs_py.usm_recorder import recording_qos

pytestmark = pytest.mark.integration

THRUSTERS = ["thruster_surge_left", "thruster_surge_right", "thruster_rear_sway",
             "thruster_rear_heave", "thruster_front_heave", "thruster_front_sway", "thruster_roll"]
JOINTS = [f"joint_{i}" for i in range(1, 9)]
NS = 1_000_000_000

Policy = Callable[[int], tuple[list[float] | None, list[float] | None]]


def write_scenario(tmp_path, **fields) -> str:
    data = {"name": "sim_node_test", "mode": "path_following", "duration": 60.0,
            "initial": {"position": [0.0, 0.0, -5.0]},
            "path": {"waypoints": [[0.0, 0.0, -5.0], [10.0, 0.0, -5.0]]}}
    data.update(fields)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def start_sim(nodes, scenario: str, **params):
    args = ["--ros-args", "-p", f"scenario:={scenario}"]
    for key, value in params.items():
        if isinstance(value, list):
            value = "[" + ",".join(f"'{v}'" for v in value) + "]"
        elif isinstance(value, bool):
            value = str(value).lower()
        args += ["-p", f"{key}:={value}"]
    return nodes.start("usm_sim", *args)


class SimClient(InProcessProbe):
    """Subscribes to everything the simulator publishes; answers odometry with commands."""

    def __init__(self, thrust: bool = False, joints: bool = False) -> None:
        super().__init__("sim_test_client")
        self.odom: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.joint_states: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.thrust: dict[int, np.ndarray] = {}
        self.status: list[dict[str, str]] = []
        self.latched: dict[str, object] = {}
        self.policy: Policy | None = None
        n = self.node
        n.create_subscription(Odometry, c.ODOM, self._on_odom, c.STATE_QOS)
        n.create_subscription(JointState, c.JOINT_STATES, self._on_joints, c.STATE_QOS)
        n.create_subscription(JointState, c.THRUST, self._on_thrust, c.STATE_QOS)
        # every status, even when this client falls behind the simulator
        n.create_subscription(DiagnosticArray, c.STATUS, self._on_status, recording_qos())
        n.create_subscription(String, c.ROBOT_DESCRIPTION,
                              lambda m: self.latched.__setitem__("urdf", m.data), c.LATCHED_QOS)
        n.create_subscription(MarkerArray, c.OBSTACLES,
                              lambda m: self.latched.__setitem__("obstacles", m), c.LATCHED_QOS)
        self.thrust_pub = n.create_publisher(JointState, c.THRUST_CMD, c.COMMAND_QOS) if thrust else None
        self.joint_pub = n.create_publisher(JointState, c.JOINT_CMD, c.COMMAND_QOS) if joints else None

    def _on_odom(self, msg: Odometry) -> None:
        t = time_from_msg(msg.header.stamp)
        self.odom[t] = odometry_from_msg(msg)
        if self.policy is not None:
            thrust, joints = self.policy(t)
            if thrust is not None and self.thrust_pub is not None:
                self.thrust_pub.publish(joint_state_to_msg(t, THRUSTERS, effort=thrust))
            if joints is not None and self.joint_pub is not None:
                self.joint_pub.publish(joint_state_to_msg(t, JOINTS, position=joints))

    def _on_joints(self, msg: JointState) -> None:
        assert list(msg.name) == JOINTS
        self.joint_states[time_from_msg(msg.header.stamp)] = (np.array(msg.position),
                                                              np.array(msg.velocity))

    def _on_thrust(self, msg: JointState) -> None:
        assert list(msg.name) == THRUSTERS
        self.thrust[time_from_msg(msg.header.stamp)] = np.array(msg.effort)

    def _on_status(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == "usm_sim":
                self.status.append({kv.key: kv.value for kv in status.values})

    @property
    def last_stamp(self) -> int:
        return max(self.odom) if self.odom else -1

    def spin_until(self, done: Callable[[], bool], timeout: float, proc=None) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if proc is not None and proc.proc.poll() is not None:
                pytest.fail(f"usm_sim exited with {proc.proc.returncode}")
            if time.monotonic() > deadline:
                pytest.fail(f"timed out after {timeout} s (last odometry stamp "
                            f"{self.last_stamp / NS:.2f} s)")
            self.executor.spin_once(timeout_sec=0.05)


@pytest.fixture
def client_factory(ros_env):
    clients: list[SimClient] = []

    def make(**kwargs) -> SimClient:
        clients.append(SimClient(**kwargs))
        return clients[-1]
    yield make
    for client in clients:
        client.close()


ZERO_THRUST = [0.0] * 7


def test_zero_thrust_20_s_drifts_less_than_1_cm_and_latched_topics(nodes, client_factory, tmp_path):
    scenario = write_scenario(tmp_path, obstacles=[
        {"type": "cylinder", "position": [5.0, 3.0, -5.0], "radius": 0.5, "length": 6.0},
        {"type": "compound", "parts": [{"type": "sphere", "position": [8.0, 0.0, -5.0], "radius": 0.4},
                                       {"type": "box", "position": [8.0, 0.0, -4.0],
                                        "size": [0.5, 0.5, 0.5]}]}])
    client = client_factory(thrust=True)
    client.policy = lambda t: (ZERO_THRUST, None)
    proc = start_sim(nodes, scenario, expected_commands=[c.THRUST_CMD], duration=20.0)
    client.spin_until(lambda: client.last_stamp >= 20 * NS and "obstacles" in client.latched
                      and "urdf" in client.latched, 60.0, proc)
    start, end = client.odom[min(client.odom)][0], client.odom[20 * NS][0]
    drift = np.linalg.norm(end - [0.0, 0.0, -5.0])
    print(f"base drift after 20 s at zero thrust: {drift * 1000:.3f} mm")
    assert np.allclose(start, [0.0, 0.0, -5.0]) and drift < 0.01
    stamps = sorted(client.odom)
    assert all(t % (NS // 20) == 0 for t in stamps)              # t_k = k * 50 ms exactly
    assert "<robot" in client.latched["urdf"] and "thruster_roll" in client.latched["urdf"]
    assert len(client.latched["obstacles"].markers) == 3
    client.spin_until(lambda: client.status and client.status[-1]["finished"] == "true", 10.0, proc)
    assert float(client.status[-1]["sim_time"]) == 20.0 and client.status[-1]["contacts"] == "0"


def test_surge_speed_rises_with_thrust(nodes, client_factory, tmp_path):
    levels, phase = (10.0, 20.0, 40.0), 15.0           # N total, s per level (surge tau ~3 s)

    def policy(t):
        level = levels[min(int(t / NS // phase), len(levels) - 1)]
        return [level / 2, level / 2, 0.0, 0.0, 0.0, 0.0, 0.0], None
    client = client_factory(thrust=True)
    client.policy = policy
    proc = start_sim(nodes, write_scenario(tmp_path), expected_commands=[c.THRUST_CMD],
                     duration=phase * len(levels))
    client.spin_until(lambda: client.last_stamp >= int(phase * len(levels) * NS), 90.0, proc)
    speeds = []
    for i, level in enumerate(levels):
        end = int((i + 1) * phase * NS)
        u_end, u_before = client.odom[end][2][0], client.odom[end - NS][2][0]
        print(f"surge thrust {level:5.1f} N -> surge speed {u_end:.3f} m/s")
        assert u_end == pytest.approx(u_before, rel=0.02)        # steady
        applied = client.thrust[end - NS]
        assert applied[:2] == pytest.approx([level / 2, level / 2])
        speeds.append(u_end)
    assert 0.0 < speeds[0] < speeds[1] < speeds[2]


def test_current_carries_idle_robot(nodes, client_factory, tmp_path):
    client = client_factory(thrust=True)
    client.policy = lambda t: (ZERO_THRUST, None)
    nodes.env = {k: v for k, v in nodes.env.items() if k != "DISPLAY"}   # headless
    # a cross current: the slender body's large normal drag carries it along quickly
    proc = start_sim(nodes, write_scenario(tmp_path, current=[0.0, 0.2, 0.0]),
                     expected_commands=[c.THRUST_CMD], duration=15.0, viewer=True)
    client.spin_until(lambda: client.last_stamp >= 15 * NS, 60.0, proc)
    proc.proc.terminate()                                       # SIGTERM: clean exit
    assert proc.proc.wait(15.0) == 0
    assert "no DISPLAY" in (tmp_path / "usm_sim.log").read_text()   # viewer skipped
    position, _, twist = client.odom[15 * NS]
    print(f"after 15 s in a 0.2 m/s current: y = {position[1]:.2f} m, sway {twist[1]:.3f} m/s")
    assert twist[1] > 0.15 and position[1] > 1.5
    assert abs(position[0]) < 1e-3


def test_joint_step_followed_within_0_3_s(nodes, client_factory, tmp_path):
    step_at, amplitude = 0.5, 0.2
    target = np.zeros(8)
    target[[0, 3]] = amplitude                       # the tail joint and a middle joint

    def policy(t):
        return ZERO_THRUST, list(target if t >= step_at * NS else np.zeros(8))
    client = client_factory(thrust=True, joints=True)
    client.policy = policy
    proc = start_sim(nodes, write_scenario(tmp_path),
                     expected_commands=[c.THRUST_CMD, c.JOINT_CMD], duration=1.5)
    client.spin_until(lambda: client.last_stamp >= int(1.5 * NS), 60.0, proc)
    settled = [t for t in client.joint_states if t >= int((step_at + 0.3) * NS)]
    assert settled
    for t in settled:
        q = client.joint_states[t][0]
        assert np.abs(q - target).max() < 0.1 * amplitude, (t / NS, q)
    before = [client.joint_states[t][0] for t in client.joint_states if t <= step_at * NS]
    assert np.abs(before).max() < 1e-6


def test_watchdog_zeroes_stale_thrust_in_realtime(nodes, client_factory, tmp_path):
    client = client_factory(thrust=True)
    commanding = {"on": True}
    client.policy = lambda t: ([20.0] * 7 if commanding["on"] else None, None)
    proc = start_sim(nodes, write_scenario(tmp_path), mode="realtime", real_time_factor=1.0,
                     watchdog_timeout=0.5)
    client.spin_until(lambda: any(np.allclose(f, 20.0) for f in client.thrust.values()), 30.0, proc)
    commanding["on"] = False
    stopped = client.last_stamp
    client.spin_until(lambda: max(client.thrust) > stopped + int(1.5 * NS), 30.0, proc)
    later = {t: f for t, f in client.thrust.items() if t > stopped + int(1.0 * NS)}
    assert later and all(np.allclose(f, 0.0) for f in later.values())
    client.spin_until(lambda: client.status and int(client.status[-1]["watchdog_trips"]) >= 1,
                      10.0, proc)
    commanding["on"] = True                                       # fresh commands re-arm it
    resumed = client.last_stamp
    client.spin_until(lambda: any(t > resumed and np.allclose(f, 20.0)
                                  for t, f in client.thrust.items()), 10.0, proc)


def test_lockstep_silent_then_vanished_controller(nodes, client_factory, tmp_path):
    """Lockstep safety: a silent controller makes each tick time out and hold the
    last thrust, until the command is watchdog_timeout (simulated) old and thrust
    is zeroed; fresh commands re-arm it; a controller whose publisher disappears
    gets its thrust zeroed and is no longer waited for."""
    client = client_factory(thrust=True)
    commanding = {"on": True}
    client.policy = lambda t: ([20.0] * 7 if commanding["on"] else None, None)
    proc = start_sim(nodes, write_scenario(tmp_path), expected_commands=[c.THRUST_CMD],
                     lockstep_timeout=0.05, watchdog_timeout=0.5)

    def latest() -> int:
        return max(client.thrust) if client.thrust else -1
    client.spin_until(lambda: latest() >= 1 * NS, 30.0, proc)
    commanding["on"] = False                                     # silent, publisher alive
    silent = latest()
    client.spin_until(lambda: latest() >= silent + 1 * NS, 30.0, proc)
    held = [t for t, f in client.thrust.items() if silent < t <= silent + int(0.45 * NS)]
    zeroed = [t for t, f in client.thrust.items() if t >= silent + int(0.6 * NS)]
    assert held and all(np.allclose(client.thrust[t], 20.0) for t in held)
    assert zeroed and all(np.allclose(client.thrust[t], 0.0) for t in zeroed)
    client.spin_until(lambda: client.status and int(client.status[-1]["lockstep_timeouts"]) >= 5
                      and int(client.status[-1]["watchdog_trips"]) >= 1, 10.0, proc)
    commanding["on"] = True                                      # back: re-armed
    back = latest()
    client.spin_until(lambda: latest() > back + int(0.5 * NS), 30.0, proc)
    assert np.allclose(client.thrust[latest()], 20.0)
    client.policy = None
    timeouts = int(client.status[-1]["lockstep_timeouts"])
    client.node.destroy_publisher(client.thrust_pub)             # the controller is gone
    gone = latest()
    client.spin_until(lambda: latest() > gone + 2 * NS, 30.0, proc)
    later = [f for t, f in client.thrust.items() if t > gone + int(0.2 * NS)]
    assert later and all(np.allclose(f, 0.0) for f in later)
    client.spin_until(lambda: float(client.status[-1]["sim_time"]) > (gone + 2 * NS) / NS,
                      10.0, proc)
    assert int(client.status[-1]["lockstep_timeouts"]) <= timeouts + 1   # not waited for


def test_nan_and_malformed_commands_rejected_node_keeps_running(nodes, client_factory, tmp_path):
    bad = {k: v for k, v in [(0.5, [math.nan] * 7), (0.55, [math.inf] + [0.0] * 6)]}

    def policy(t):
        return bad.get(round(t / NS, 2), [10.0] * 7), None
    client = client_factory(thrust=True)
    client.policy = policy
    proc = start_sim(nodes, write_scenario(tmp_path), expected_commands=[c.THRUST_CMD],
                     lockstep_timeout=0.3, duration=1.0)
    client.spin_until(lambda: client.last_stamp >= int(0.8 * NS), 60.0, proc)
    # wrong names and lengths, straight from a second publisher
    rogue = client.node.create_publisher(JointState, c.THRUST_CMD, c.COMMAND_QOS)
    client.spin_until(lambda: rogue.get_subscription_count() > 0, 10.0, proc)
    rogue.publish(JointState(name=["no_such_thruster"], effort=[1.0]))
    rogue.publish(JointState(name=THRUSTERS, effort=[1.0, 2.0]))
    client.spin_until(lambda: client.last_stamp >= 1 * NS, 60.0, proc)
    client.spin_until(lambda: client.status and int(client.status[-1]["rejected_commands"]) >= 4,
                      10.0, proc)
    assert proc.proc.poll() is None
    for t, applied in client.thrust.items():
        assert np.all(np.isfinite(applied))
        if t > int(0.05 * NS):
            assert np.allclose(applied, 10.0), (t / NS, applied)    # bad ones never applied
    assert int(client.status[-1]["lockstep_timeouts"]) >= 2


def test_lockstep_runs_are_deterministic(nodes, client_factory, tmp_path):
    scenario = write_scenario(tmp_path, obstacles=[
        {"type": "sphere", "position": [1.9, 0.0, -5.0], "radius": 0.3}])

    def policy(t):
        s = t / NS
        thrust = [30.0, 30.0 * math.cos(s), 20.0 * math.sin(3 * s), -15.0, 10.0 * math.sin(s),
                  5.0, 8.0 * math.cos(2 * s)]
        joints = [0.4 * math.sin(2 * s + i) for i in range(8)]
        return thrust, joints

    runs = []
    for _ in range(2):
        client = client_factory(thrust=True, joints=True)
        client.policy = policy
        proc = start_sim(nodes, scenario, expected_commands=[c.THRUST_CMD, c.JOINT_CMD],
                         duration=3.0)
        client.spin_until(lambda client=client: client.last_stamp >= 3 * NS, 60.0, proc)
        assert nodes.stop(proc) == 0                       # SIGINT: clean exit
        runs.append(np.array([np.concatenate(client.odom[t]) for t in sorted(client.odom)]))
    assert runs[0].shape == runs[1].shape == (61, 13)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.allclose(runs[0][0], runs[0][-1])       # it did move


def test_duration_set_while_running_freezes_the_simulation(nodes, client_factory, tmp_path):
    """The runner stops a run by setting ``duration`` to the current time: stepping stops,
    the node stays up and says it is finished; other parameters are start-up only."""
    from usm_msgs_py.node_tools import set_remote_parameter
    client = client_factory()
    proc = start_sim(nodes, write_scenario(tmp_path))
    client.spin_until(lambda: client.last_stamp >= 1 * NS, 60.0, proc)
    # well ahead of the current time: without controllers the simulator runs ~40x real time
    target = client.last_stamp + 60 * NS
    assert set_remote_parameter(client.node, "usm_sim", "duration", target / NS, 10.0,
                                client.executor) is None
    client.spin_until(lambda: any(s.get("finished") == "true" for s in client.status), 60.0, proc)
    # the status can overtake the last tick's odometry: take the frozen time from it
    finished = next(s for s in client.status if s.get("finished") == "true")
    frozen = round(float(finished["sim_time"]) * NS)
    assert abs(frozen - target) <= 0.05 * NS           # one control period
    t_end = time.monotonic() + 1.0
    while time.monotonic() < t_end:
        client.executor.spin_once(timeout_sec=0.05)
    assert client.last_stamp == frozen and proc.proc.poll() is None
    reason = set_remote_parameter(client.node, "usm_sim", "control_period", 0.1, 10.0,
                                  client.executor)
    assert reason is not None and "start-up" in reason


def test_paused_holds_the_tick_and_republishes_it_until_released(nodes, client_factory, tmp_path):
    """``paused`` (the runner's start): no stepping, the held state re-published every
    0.5 s wall and on release; released, it steps; paused again mid-run, it holds."""
    from usm_msgs_py.node_tools import set_remote_parameter
    client = client_factory()
    proc = start_sim(nodes, write_scenario(tmp_path), paused=True)
    client.spin_until(lambda: sum(s.get("paused") == "true" for s in client.status) >= 3, 30.0,
                      proc)
    assert client.last_stamp == 0 and all(s["sim_time"] == "0.000000" for s in client.status)
    assert set_remote_parameter(client.node, "usm_sim", "paused", False, 10.0,
                                client.executor) is None
    client.spin_until(lambda: client.last_stamp >= 1 * NS, 60.0, proc)
    # the held state went out once more on release, for whatever joined during the pause
    assert any(s["paused"] == "false" and s["sim_time"] == "0.000000" for s in client.status)
    assert set_remote_parameter(client.node, "usm_sim", "paused", True, 10.0,
                                client.executor) is None
    client.status.clear()
    client.spin_until(lambda: sum(s.get("paused") == "true" for s in client.status) >= 3, 30.0,
                      proc)
    held = {s["sim_time"] for s in client.status if s.get("paused") == "true"}
    assert len(held) == 1
    assert client.last_stamp == round(float(held.pop()) * NS) and proc.proc.poll() is None
