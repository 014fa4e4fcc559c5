"""``usm_replay``: republish a bag with its original timing, and ``/clock``.

    usm_replay BAG [--rate R] [--topics T ...] [--ros-args ...]

Every message is published, as the CDR bytes stored in the bag, at its
recorded time offset divided by ``rate``, on a publisher of the recorded
type. Topics recorded as transient-local (or latched in the contract) are
republished with :data:`~usm_msgs_py.contract.LATCHED_QOS`, so the robot
description, obstacles and path reach subscribers that start later.

``/clock``: when the bag holds ``/clock`` its messages are republished as
recorded (simulated time), so nodes with ``use_sim_time`` follow the
recorded run; otherwise a ``/clock`` with the bag time is published before
every message (like ``ros2 bag play --clock``). Playback starts after
``--delay`` seconds (so subscribers can match) and the node exits when the
bag is done (after ``--linger`` seconds for the last messages to be delivered).
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

import rclpy
import rclpy.utilities
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.interfaces import QosDurability
from rosgraph_msgs.msg import Clock

from .bag import bag_info, read_raw
from .contract import CLOCK, LATCHED_QOS, STATE_QOS, TOPICS
from .node_tools import run_node
from .usm_recorder import message_class


class ReplayNode(Node):
    def __init__(self, bag: Path, rate: float, topics: list[str] | None, linger: float,
                 delay: float = 0.0) -> None:
        super().__init__("usm_replay")
        self.bag, self.rate, self.linger, self.delay = bag, rate, linger, delay
        self.publishers_: dict[str, object] = {}
        info = [t for t in bag_info(bag) if topics is None or t.name in topics]
        for topic in info:
            try:
                cls = message_class(topic.msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().warning(f"not replaying {topic.name} ({topic.msgtype}): {exc}")
                continue
            latched = (any(q.durability == QosDurability.TRANSIENT_LOCAL for q in topic.qos)
                       or (topic.name in TOPICS
                           and TOPICS[topic.name][1].durability == DurabilityPolicy.TRANSIENT_LOCAL))
            qos: QoSProfile = LATCHED_QOS if latched else STATE_QOS
            self.publishers_[topic.name] = self.create_publisher(cls, topic.name, qos)
        self.synthetic_clock = CLOCK not in self.publishers_ and (topics is None or CLOCK in topics)
        if self.synthetic_clock:
            self.clock_pub = self.create_publisher(Clock, CLOCK, STATE_QOS)
        self.count = 0
        self.done = threading.Event()
        self._thread = threading.Thread(target=self._play, daemon=True)
        self.get_logger().info(f"replaying {len(self.publishers_)} topics of {bag} at rate {rate:g}")
        self._thread.start()

    def _play(self) -> None:
        context = self.context
        start_wall = None
        start_bag = 0
        time.sleep(self.delay)
        try:
            for topic, _, log_time, raw in read_raw(self.bag, list(self.publishers_)):
                if not context.ok():
                    return
                if start_wall is None:
                    start_wall, start_bag = time.monotonic(), log_time
                due = start_wall + (log_time - start_bag) * 1e-9 / self.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                if self.synthetic_clock:
                    clock = Clock()
                    clock.clock.sec, clock.clock.nanosec = divmod(log_time, 1_000_000_000)
                    self.clock_pub.publish(clock)
                self.publishers_[topic].publish(raw)
                self.count += 1
            time.sleep(self.linger)
        finally:
            self.done.set()
            print(f"usm_replay: published {self.count} messages", file=sys.stderr, flush=True)
            rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    args_all = sys.argv[1:] if argv is None else argv
    own = rclpy.utilities.remove_ros_args(["usm_replay", *args_all])[1:]
    p = argparse.ArgumentParser(prog="replay.sh", description=__doc__.split("\n\n")[0])
    p.add_argument("bag", help="rosbag2 bag folder")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--topics", nargs="+", default=None, help="replay only these topics")
    p.add_argument("--delay", type=float, default=1.0,
                   help="s to wait before the first message, so subscribers can match (default 1)")
    p.add_argument("--linger", type=float, default=1.0,
                   help="s to keep publishers alive after the last message (default 1)")
    args = p.parse_args(own)
    if not args.rate > 0:
        p.error("--rate must be > 0")
    if not Path(args.bag).exists():
        p.error(f"{args.bag}: no such bag")
    return run_node(lambda: ReplayNode(Path(args.bag), args.rate, args.topics, args.linger,
                                       args.delay),
                    args=["usm_replay", *args_all])
