"""usm_recorder over DDS: every message type of the contract reads back identical
(the stored bytes are the wire CDR, whose alignment padding bytes are not
specified, so identity is checked on the decoded messages),
the bag opens with rosbags' AnyReader and mcap's reader, SIGKILL leaves a readable bag,
topic selection works."""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Vector3Stamped
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from conftest import InProcessProbe
from usm_msgs_py import contract, convert
from usm_msgs_py.bag import read_bag
from usm_msgs_py.scenario import Obstacle, Primitive
from usm_msgs_py.usm_recorder import message_class

pytestmark = pytest.mark.timeout(120)


def sample_messages(k: int) -> dict[str, object]:
    """One message of every topic of the contract, different for each k."""
    t = 1_000_000 * (k + 1)
    names = [f"joint_{i}" for i in range(1, 9)]
    obstacles = (Obstacle((Primitive("cylinder", (3.0, 1.0, -2.0), (0.1, 0.0, 0.2), radius=0.5,
                                     length=4.0),)),
                 Obstacle((Primitive("box", (1.0, 2.0, 3.0), size=(1.0, 2.0, 0.5)),
                           Primitive("sphere", (0.0, 0.0, 1.0), radius=0.3)), compound=True))
    status = DiagnosticArray(header=convert.header(t, ""), status=[DiagnosticStatus(
        level=DiagnosticStatus.WARN, name="usm_sim", message="ok",
        values=[KeyValue(key="sim_time", value=str(k * 0.01)), KeyValue(key="contacts", value="0")])])
    rng = np.random.default_rng(k)
    return {
        contract.ROBOT_DESCRIPTION: String(data=f"<robot name='usm{k}'/>"),
        contract.CLOCK: Clock(clock=convert.time_to_msg(t)),
        contract.ODOM: convert.odometry_to_msg(t, rng.normal(size=3), [0.0, 0.0, np.sin(k), np.cos(k)],
                                               rng.normal(size=6)),
        contract.JOINT_STATES: convert.joint_state_to_msg(t, names, rng.normal(size=8), rng.normal(size=8)),
        contract.OBSTACLES: convert.obstacles_to_markers(obstacles, t),
        contract.PATH: convert.path_to_msg(t, rng.normal(size=(4, 3))),
        contract.GOAL: PointStamped(header=convert.header(t, "world"),
                                    point=convert.point_to_msg(rng.normal(size=3))),
        contract.PATH_ACTIVE: convert.path_to_msg(t, rng.normal(size=(3, 3))),
        contract.GOAL_ACTIVE: PointStamped(header=convert.header(t, "world"),
                                           point=convert.point_to_msg(rng.normal(size=3))),
        contract.LOS: Vector3Stamped(header=convert.header(t, "world"),
                                     vector=convert.vector3_to_msg(rng.normal(size=3))),
        contract.CMD_VEL: convert.twist_stamped_to_msg(t, rng.normal(size=6)),
        contract.JOINT_CMD: convert.joint_state_to_msg(t, names, rng.normal(size=8), rng.normal(size=8)),
        contract.NOMINAL_CMD_VEL: convert.twist_stamped_to_msg(t, rng.normal(size=6)),
        contract.NOMINAL_JOINT_CMD: convert.joint_state_to_msg(t, names, rng.normal(size=8),
                                                               rng.normal(size=8)),
        contract.WRENCH_CMD: convert.wrench_stamped_to_msg(t, rng.normal(size=6)),
        contract.THRUST_CMD: convert.joint_state_to_msg(t, ["thruster_a", "thruster_b"], effort=[1.5, -40.0]),
        contract.THRUST: convert.joint_state_to_msg(t, ["thruster_a", "thruster_b"], effort=[1.25, -40.0]),
        contract.STATUS: status,
    }


@pytest.fixture
def ros_node(ros_env):
    probe = InProcessProbe("recorder_test_publisher")
    yield probe.node
    probe.close()


def _publishers(node, topics, depth: int = 10):
    """One publisher per topic with the contract's QoS, but a history of ``depth``:
    a latched (depth 1) publisher may replace a sample before a slow subscriber took it,
    and this test counts every sample."""
    pubs = {}
    for topic in topics:
        msgtype, qos = contract.TOPICS[topic] if topic in contract.TOPICS else ("std_msgs/msg/String",
                                                                              contract.STATE_QOS)
        qos = QoSProfile(history=qos.history, depth=depth, reliability=qos.reliability,
                         durability=qos.durability)
        pubs[topic] = node.create_publisher(message_class(msgtype), topic, qos)
    return pubs


def _wait_recorded(bag, counts: dict[str, int], timeout=60.0):
    """Until the recorder's metadata.yaml (refreshed every flush) counts at least ``counts``."""
    import yaml
    deadline = time.monotonic() + timeout
    have: dict[str, int] = {}
    while time.monotonic() < deadline:
        try:
            info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            have = {t["topic_metadata"]["name"]: t["message_count"]
                    for t in info["topics_with_message_count"]}
            if all(have.get(topic, 0) >= n for topic, n in counts.items()):
                return
        except (OSError, KeyError, TypeError):
            pass
        time.sleep(0.2)
    raise AssertionError(f"the recorder did not record {counts} within {timeout} s; it has {have}")


def _wait_matched(pubs, timeout=30.0):
    deadline = time.monotonic() + timeout
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        assert time.monotonic() < deadline, [t for t, p in pubs.items() if p.get_subscription_count() == 0]
        time.sleep(0.05)


def test_every_contract_type_reads_back_identical(nodes, ros_node, tmp_path):
    bag = tmp_path / "bag"
    extra = "/usm/extra_topic"           # not in the contract: found by graph discovery
    pubs = _publishers(ros_node, [*contract.TOPICS, extra, "/not_recorded"])
    rec = nodes.start("usm_recorder", "--ros-args", "-p", f"output:={bag}",
                      "-p", "discovery_period:=0.1")
    _wait_matched({t: p for t, p in pubs.items() if t != "/not_recorded"})
    sent: dict[str, list] = {t: [] for t in pubs}
    n = 5
    for k in range(n):
        for topic, msg in sample_messages(k).items():
            pubs[topic].publish(msg)
            sent[topic].append(msg)
        extra_msg = String(data=f"extra {k}")
        pubs[extra].publish(extra_msg)
        sent[extra].append(extra_msg)
        pubs["/not_recorded"].publish(String(data="x"))
        time.sleep(0.05)
    _wait_recorded(bag, {topic: len(msgs) for topic, msgs in sent.items() if topic != "/not_recorded"})
    assert nodes.stop(rec) == 0

    got: dict[str, list] = {}
    types = {}
    for m in read_bag(bag):
        types[m.topic] = m.msgtype
        msg = deserialize_message(m.raw, message_class(m.msgtype))
        if m.topic == contract.STATUS and msg.status[0].name == contract.RECORDER_NODE:
            continue                     # the recorder's own status, recorded like any other
        got.setdefault(m.topic, []).append(msg)
    assert "/not_recorded" not in got
    for topic in [*contract.TOPICS, extra]:
        # what was sent, through the same CDR round trip (float32 fields round to float32)
        cls = type(sent[topic][0])
        expected = [deserialize_message(serialize_message(msg), cls) for msg in sent[topic]]
        assert got.get(topic) == expected, topic
        assert types[topic] == contract.TOPICS.get(topic, ("std_msgs/msg/String",))[0]
    # and field by field through rosbags' deserialisation
    msgs = {m.topic: m.msg for m in read_bag(bag, [contract.ODOM, contract.OBSTACLES])}
    assert msgs[contract.ODOM].child_frame_id == "base_link"
    assert msgs[contract.OBSTACLES].markers[0].scale.z == pytest.approx(4.0)
    assert len(convert.obstacles_from_markers(msgs[contract.OBSTACLES])) == 2
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        count = sum(1 for _ in reader.iter_messages())
    assert topics == set(contract.TOPICS) | {extra} | set(contract.DERIVED_TOPICS)
    assert count > sum(len(v) for v in got.values())     # + the recorder's status


def test_status_reports_matched_publishers_and_what_was_recorded(nodes, ros_node, tmp_path):
    """``publishers/<topic>`` counts what the recorder's subscription has matched and
    follows publishers that come and go; ``messages/<topic>`` and ``status_from`` say
    what was recorded (the runner releases the simulator on these)."""
    from rclpy.executors import SingleThreadedExecutor
    reports: list[dict[str, str]] = []
    ros_node.create_subscription(
        DiagnosticArray, contract.STATUS,
        lambda m: reports.extend({kv.key: kv.value for kv in s.values} for s in m.status
                                 if s.name == contract.RECORDER_NODE), contract.STATUS_QOS)
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)

    def wait_for(key: str, value: str, timeout: float = 30.0) -> dict[str, str]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if reports and reports[-1].get(key) == value:
                return reports[-1]
        raise AssertionError(f"no recorder status with {key} = {value}; last {reports[-1:]}")

    odom = ros_node.create_publisher(Odometry, contract.ODOM, contract.STATE_QOS)
    bag = tmp_path / "bag"
    rec = nodes.start("usm_recorder", "--ros-args", "-p", f"output:={bag}",
                      "-p", "discovery_period:=0.1")
    first = wait_for(f"publishers/{contract.ODOM}", "1")
    assert first["bag"] == str(bag) and first[f"publishers/{contract.JOINT_STATES}"] == "0"
    assert first[f"messages/{contract.ODOM}"] == "0"
    # what it recorded, and whose status: the recorder's own, and this one's
    odom.publish(sample_messages(0)[contract.ODOM])
    wait_for(f"messages/{contract.ODOM}", "1")
    status = ros_node.create_publisher(DiagnosticArray, contract.STATUS, contract.STATUS_QOS)
    _wait_matched({contract.STATUS: status})
    status.publish(sample_messages(0)[contract.STATUS])          # from "usm_sim"
    wait_for("status_from", "usm_recorder,usm_sim")
    second = ros_node.create_publisher(Odometry, contract.ODOM, contract.STATE_QOS)
    wait_for(f"publishers/{contract.ODOM}", "2")
    ros_node.destroy_publisher(odom)
    ros_node.destroy_publisher(second)
    wait_for(f"publishers/{contract.ODOM}", "0")
    executor.shutdown()
    assert nodes.stop(rec) == 0


def test_topic_selection_and_latched_before_start(nodes, ros_node, tmp_path):
    """Only the chosen topics; a latched path published before the recorder started is recorded."""
    pubs = _publishers(ros_node, [contract.PATH, contract.ODOM, contract.CLOCK])
    path = convert.path_to_msg(0, np.array([[0.0, 0, 0], [5, 0, 0]]))
    pubs[contract.PATH].publish(path)
    bag = tmp_path / "bag"
    rec = nodes.start("usm_recorder", "--ros-args", "-p", f"output:={bag}",
                      "-p", f"topics:=[{contract.PATH}, /usm/od*]")
    _wait_matched({t: pubs[t] for t in (contract.PATH, contract.ODOM)})
    for k in range(3):
        msg = sample_messages(k)
        pubs[contract.ODOM].publish(msg[contract.ODOM])
        pubs[contract.CLOCK].publish(msg[contract.CLOCK])
    _wait_recorded(bag, {contract.PATH: 1, contract.ODOM: 3})
    assert nodes.stop(rec) == 0
    topics = [m.topic for m in read_bag(bag)]
    assert topics.count(contract.PATH) == 1 and topics.count(contract.ODOM) == 3
    assert contract.CLOCK not in topics
    stored = next(m.raw for m in read_bag(bag, [contract.PATH]))
    assert deserialize_message(stored, message_class("nav_msgs/msg/Path")) == path


def test_sigkill_mid_recording_leaves_a_readable_bag(nodes, ros_node, tmp_path):
    bag = tmp_path / "bag"
    # a deep publisher queue: a recorder slowed down by a busy machine loses nothing
    pubs = {contract.CLOCK: ros_node.create_publisher(Clock, contract.CLOCK, 1000)}
    rec = nodes.start("usm_recorder", "--ros-args", "-p", f"output:={bag}",
                      "-p", "flush_period:=0.2")
    _wait_matched(pubs)
    for k in range(200):
        pubs[contract.CLOCK].publish(sample_messages(k)[contract.CLOCK])
        time.sleep(0.002)
    _wait_recorded(bag, {contract.CLOCK: 200})    # a flush has put all 200 on disk
    for k in range(200, 220):            # still in flight when the recorder dies
        pubs[contract.CLOCK].publish(sample_messages(k)[contract.CLOCK])
    os.killpg(rec.proc.pid, signal.SIGKILL)
    rec.proc.wait()
    secs = [m.msg.clock.nanosec for m in read_bag(bag, [contract.CLOCK])]
    assert len(secs) >= 200
    assert secs[:200] == [1_000_000 * (k + 1) for k in range(200)]
    with open(next(bag.glob("*.mcap")), "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages(topics=[contract.CLOCK])) == len(secs)


def test_existing_output_folder_is_refused_with_a_message(nodes, tmp_path):
    """A bag is never overwritten: an existing folder is a fatal, named error, not a traceback."""
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "keep.txt").write_text("earlier run")
    rec = nodes.start("usm_recorder", "--ros-args", "-p", f"output:={bag}")
    assert rec.proc.wait(timeout=30) == 2
    log = (tmp_path / "usm_recorder.log").read_text()
    assert "exists already" in log and "Traceback" not in log, log
    assert [p.name for p in bag.iterdir()] == ["keep.txt"]
