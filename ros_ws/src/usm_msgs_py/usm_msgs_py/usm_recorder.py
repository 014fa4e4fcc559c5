"""``usm_recorder``: record topics of the graph to a rosbag2 bag (MCAP storage).

Parameters (all read once at start-up):

* ``output`` (string): the bag folder to create; default ``usm_bag_<date>_<time>``
  in the working directory. It must not exist.
* ``topics`` (string array): topic names or shell patterns (``fnmatch``) to
  record; default ``["/usm/*", "/clock", "/robot_description"]``.
  Record only some topics with e.g.
  ``--ros-args -p "topics:=[/usm/odom, /usm/path, /clock]"``.
* ``discovery_period`` (s, wall clock): how often the graph is searched for new
  matching topics (topics that appear later are recorded from then on).
* ``flush_period`` (s, wall clock): how often the chunk in progress is
  written to disk; a SIGKILL loses at most this much.
* ``chunk_size`` (bytes): MCAP chunk size.
* ``status_period`` (s, wall clock): the status (below) is re-sent when this
  long has passed at a graph search, and at the next graph search when what
  it says of the publishers changed.
* ``derived`` (string array): derivers (:mod:`usm_msgs_py.derived_topics`) whose
  topics are written beside the recorded ones; default ``["tf"]``: ``/tf`` and
  ``/usm/thrust_markers`` from the recorded description, states and thrust
  (``usm_motion_control.tf_bag``), for Foxglove's 3D panel. ``[""]`` for none.

Status: ``/usm/status``, name ``usm_recorder``, keys, per recorded topic,
``publishers/<topic>`` (publishers its subscription has matched) and
``messages/<topic>`` (messages recorded); ``status_from`` (comma-separated
names of the nodes whose ``/usm/status`` was recorded), ``messages`` (total)
and ``bag``. A message recorded is proof that its publisher has matched the
recorder (a match is made on each side separately), so the runner releases
the simulator on ``messages/`` and ``status_from``. The status is stamped
with the node's clock (simulated time under ``use_sim_time``) and, like
every status, recorded when ``/usm/status`` is.

Every subscription is raw (``raw=True``): the CDR bytes go into the bag
unchanged. The topics of the contract (:data:`usm_msgs_py.contract.TOPICS`)
that match are subscribed at start-up, before any publisher exists, with the
contract's type and durability, so the first messages of a run are not lost
while discovery catches up. Other matching topics are found on the graph; a
topic whose publishers are transient-local is subscribed transient-local (so
the description, obstacles, path and goal published before the recorder
started are recorded); best-effort publishers get a best-effort subscription,
everything else reliable. Every subscription has a deep queue
(:func:`recording_qos`), so a recorder that falls behind for a moment loses
nothing. The bag is finalised on SIGINT/SIGTERM (``on_shutdown``).
Each message's ``log_time`` is its receive time; its ``publish_time`` is the
same (the events executor hands a callback no message info; MCAP asks for
the log time where the publish time is not known).
"""
from __future__ import annotations

import fnmatch
import importlib
import sys
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from . import derived_topics
from .bag import DEFAULT_CHUNK_SIZE, BagWriter, qos_profile
from .contract import CLOCK, RECORDER_NODE, ROBOT_DESCRIPTION, STATUS, STATUS_QOS, TOPICS
from .convert import status_array
from .node_tools import declare, run_node

DEFAULT_TOPICS = ["/usm/*", CLOCK, ROBOT_DESCRIPTION]
DEFAULT_DERIVED = ["tf"]
RECORD_DEPTH = 1000


def message_class(typename: str) -> type:
    """The Python class of a ROS 2 message type given as ``pkg/msg/Type``."""
    package, kind, name = typename.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _duration(d: Any) -> QosTime:
    ns = int(d.nanoseconds)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def offered_qos(info: TopicEndpointInfo) -> Qos:
    """A publisher's QoS as a rosbags Qos record (rosbag2's ``offered_qos_profiles``)."""
    q = info.qos_profile

    def enum(cls: type, policy: Any) -> Any:
        return cls.__members__.get(policy.name, cls.UNKNOWN)

    return Qos(enum(QosHistory, q.history), int(q.depth), enum(QosReliability, q.reliability),
               enum(QosDurability, q.durability), _duration(q.deadline), _duration(q.lifespan),
               enum(QosLiveliness, q.liveliness), _duration(q.liveliness_lease_duration),
               bool(q.avoid_ros_namespace_conventions))


def contract_qos(profile: QoSProfile) -> Qos:
    """The QoS a contract publisher offers, as a rosbags Qos record."""
    return qos_profile(reliable=profile.reliability == ReliabilityPolicy.RELIABLE,
                       transient_local=profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                       depth=int(profile.depth))


def subscription_qos(publishers: list[TopicEndpointInfo]) -> QoSProfile:
    """A QoS that matches every publisher and keeps what they keep for late joiners."""
    if any(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers):
        return recording_qos(True, latched=True)
    reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    return recording_qos(reliable)


def recording_qos(reliable: bool = True, latched: bool = False) -> QoSProfile:
    """A subscription that must see every message even while its node falls behind:
    up to RECORD_DEPTH samples wait to be taken (the recorder's, the runner's);
    ``latched``: transient-local, to also get what was published before it joined."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__(RECORDER_NODE)
        output = declare(self, "output", "", "bag folder to create (must not exist); "
                         "default usm_bag_<date>_<time> in the working directory")
        self.patterns: list[str] = list(declare(
            self, "topics", list(DEFAULT_TOPICS),
            "topic names or fnmatch patterns to record"))
        discovery = declare(self, "discovery_period", 0.5,
                            "s (wall clock) between searches of the graph for topics", 0.05, 60.0)
        flush = declare(self, "flush_period", 1.0,
                        "s (wall clock) between writes of the chunk in progress to disk", 0.05, 60.0)
        chunk_size = declare(self, "chunk_size", DEFAULT_CHUNK_SIZE, "MCAP chunk size, bytes",
                             1024, 64 * 1024 * 1024)
        self.status_period = declare(self, "status_period", 1.0,
                                     "s (wall clock) at most between two status reports",
                                     0.05, 60.0)
        derived = [n for n in declare(self, "derived", list(DEFAULT_DERIVED),
                                      "derivers of bag-only topics (/tf ...); [''] for none") if n]
        path = Path(output or time.strftime("usm_bag_%Y%m%d_%H%M%S"))
        try:
            self.writer = BagWriter(path, chunk_size=chunk_size)
        except OSError as error:          # the folder exists, or cannot be created
            self.get_logger().fatal(f"output: {error}")
            raise SystemExit(2) from None
        self._unknown: set[str] = set()
        self._recorded: dict[str, Subscription] = {}
        self._status_from: set[str] = set()
        self._reported: tuple[Any, float] | None = None   # (what changes it, wall time)
        self.pub_status = self.create_publisher(DiagnosticArray, STATUS, STATUS_QOS)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(discovery, self._search_and_report, clock=self._wall)
        self.create_timer(flush, self.writer.flush, clock=self._wall)
        self.get_logger().info(f"recording {self.patterns} to {path}")
        try:
            self.derivers = list(derived_topics.load(derived).values())
        except KeyError as error:
            self.get_logger().fatal(f"derived: {error}")
            raise SystemExit(2) from None
        self._feeds: dict[str, list[derived_topics.Deriver]] = {}
        for deriver in self.derivers:
            for topic, msgtype in deriver.outputs.items():
                self.writer.add_topic(topic, msgtype, [qos_profile()])
            for topic in deriver.inputs:
                self._feeds.setdefault(topic, []).append(deriver)
        for topic, (msgtype, profile) in TOPICS.items():
            if self.wanted(topic):
                latched = profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                self.subscribe(topic, msgtype, [contract_qos(profile)], recording_qos(True, latched))
        self.discover()

    def wanted(self, topic: str) -> bool:
        return any(fnmatch.fnmatchcase(topic, p) for p in self.patterns)

    def discover(self) -> None:
        """Subscribe to every matching topic of the graph not recorded yet."""
        for topic, types in self.get_topic_names_and_types():
            if self.writer.has_topic(topic) or topic in self._unknown or not self.wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue            # only subscribers so far: wait for a publisher's QoS
            self.subscribe(topic, types[0], [offered_qos(p) for p in publishers],
                           subscription_qos(publishers))

    def subscribe(self, topic: str, msgtype: str, offered: list[Qos], qos: QoSProfile) -> None:
        try:
            cls = message_class(msgtype)
            self.writer.add_topic(topic, msgtype, offered)
        except (KeyError, ImportError, AttributeError, ValueError) as exc:
            self.get_logger().warning(f"not recording {topic} ({msgtype}): {exc}")
            self._unknown.add(topic)
            return
        self._recorded[topic] = self.create_subscription(cls, topic, self._callback(topic), qos,
                                                         raw=True)
        self.get_logger().info(f"recording {topic} ({msgtype})")

    def matched_publishers(self) -> dict[str, int]:
        """Per recorded topic, how many publishers its subscription has matched."""
        return {topic: sub.get_publisher_count() for topic, sub in self._recorded.items()}

    def _search_and_report(self) -> None:
        self.discover()
        matched, recorded = self.matched_publishers(), self.writer.topic_counts()
        status_from = ",".join(sorted(self._status_from))
        # what the runner waits on: matches, which topics have messages, whose status
        news = (matched, {t for t, n in recorded.items() if n}, status_from)
        now = self._wall.now().nanoseconds * 1e-9
        if (self._reported is not None and news == self._reported[0]
                and now - self._reported[1] < self.status_period):
            return
        self._reported = (news, now)
        values = {f"publishers/{topic}": str(n) for topic, n in matched.items()}
        values |= {f"messages/{topic}": str(recorded.get(topic, 0)) for topic in matched}
        values |= {"status_from": status_from, "messages": str(sum(recorded.values())),
                   "bag": str(self.writer.path)}
        self.pub_status.publish(status_array(
            RECORDER_NODE, self.get_clock().now().nanoseconds, values,
            f"recording {len(matched)} topics"))

    def _callback(self, topic: str):
        writer = self.writer

        feeds = self._feeds.get(topic, [])

        def record(data: bytes) -> None:
            if writer.closed:
                return
            now = time.time_ns()
            writer.write(topic, now, data)
            for deriver in feeds:
                try:
                    derived = deriver.feed(topic, data)
                except Exception as exc:  # noqa: BLE001 - a deriver's failure must not stop recording
                    self.get_logger().warning(f"{type(deriver).__name__} on {topic}: {exc!r}",
                                              throttle_duration_sec=5.0)
                    continue
                for out_topic, out_data in derived:
                    writer.write(out_topic, now, out_data)

        def record_status(data: bytes) -> None:
            record(data)                # recorded as received, whatever follows
            try:
                msg = deserialize_message(data, DiagnosticArray)
            except Exception as exc:  # noqa: BLE001 - bytes from the wire: report, keep recording
                self.get_logger().warning(f"{STATUS}: undecodable message: {exc}",
                                          throttle_duration_sec=5.0)
                return
            self._status_from.update(s.name for s in msg.status)
        return record_status if topic == STATUS else record

    def on_shutdown(self) -> None:
        self.writer.close()
        # rclpy is already shut down here (its logger could not reach /rosout)
        print(f"usm_recorder: bag closed: {self.writer.path} "
              f"({self.writer.message_count} messages)", file=sys.stderr, flush=True)


def main() -> int:
    return run_node(RecorderNode)
