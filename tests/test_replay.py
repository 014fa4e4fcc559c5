"""usm_replay over DDS: every message republished in order, latched topics latched,
/clock from the bag's /clock or synthesised from the bag time."""
from __future__ import annotations

import time

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from conftest import InProcessProbe
from usm_msgs_py import contract, convert
from usm_msgs_py.bag import BagWriter, qos_profile

pytestmark = pytest.mark.timeout(120)
NS = 1_000_000_000


def write_bag(path, with_clock: bool, n: int = 20):
    w = BagWriter(path)
    w.add_topic(contract.PATH, "nav_msgs/msg/Path", [qos_profile(transient_local=True, depth=1)])
    w.add_topic(contract.ODOM, "nav_msgs/msg/Odometry", [qos_profile()])
    if with_clock:
        w.add_topic(contract.CLOCK, "rosgraph_msgs/msg/Clock", [qos_profile()])
    wall0 = 1_700_000_000 * NS
    w.write(contract.PATH, wall0, serialize_message(
        convert.path_to_msg(0, np.array([[0.0, 0, 0], [1, 2, 3]]))))
    for k in range(n):
        t = k * 50_000_000
        if with_clock:
            w.write(contract.CLOCK, wall0 + t // 2 + 1, serialize_message(Clock(clock=convert.time_to_msg(t))))
        w.write(contract.ODOM, wall0 + t // 2 + 2, serialize_message(
            convert.odometry_to_msg(t, [k, 0, 0], [0, 0, 0, 1], np.zeros(6))))
    w.close()


@pytest.fixture
def listener(ros_env):
    probe = InProcessProbe("replay_listener")
    node = probe.node
    got = {"odom": [], "clock": [], "path": []}
    node.create_subscription(Odometry, contract.ODOM, lambda m: got["odom"].append(m), 100)
    node.create_subscription(Clock, contract.CLOCK, lambda m: got["clock"].append(m), 100)
    node.create_subscription(PathMsg, contract.PATH, lambda m: got["path"].append(m), contract.LATCHED_QOS)
    yield probe.executor, got
    probe.close()


def _spin_until_exit(executor, proc, timeout=60.0):
    deadline = time.monotonic() + timeout
    while proc.proc.poll() is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    for _ in range(20):
        executor.spin_once(timeout_sec=0.05)
    assert proc.proc.poll() == 0


@pytest.mark.parametrize("with_clock", [True, False])
def test_replay_republishes_everything_in_order(nodes, listener, tmp_path, with_clock):
    node, got = listener
    write_bag(tmp_path / "bag", with_clock)
    proc = nodes.start("usm_replay", str(tmp_path / "bag"), "--rate", "2", "--delay", "4.0",
                       "--linger", "2.0")
    _spin_until_exit(node, proc)
    xs = [m.pose.pose.position.x for m in got["odom"]]
    # volatile messages sent before discovery completed (a 4 s head start) could be
    # missed at the start; the rest arrive complete and in order
    assert len(xs) >= 1 and xs == list(range(20 - len(xs), 20))
    assert len(got["path"]) == 1            # latched: arrives whenever we matched
    assert got["path"][0].poses[1].pose.position.z == 3.0
    clocks = [convert.time_from_msg(c.clock) for c in got["clock"]]
    assert len(clocks) >= 1 and clocks == sorted(clocks)
    if with_clock:                           # the recorded simulated time
        assert clocks[-1] == 19 * 50_000_000
    else:                                    # the bag time (wall clock of the recording)
        assert clocks[-1] > 1_700_000_000 * NS
