"""Relay nodes for ``bench_rclpy_floor``: each takes ``/chain/hop_K`` and publishes the same
Odometry on ``/chain/hop_K+1``, with rclpy's EventsExecutor (as every graph node).

    python rclpy_chain.py FIRST LAST     # relays FIRST..LAST-1 in this one process

No work at all in the callbacks: what a hop costs here is rclpy and DDS alone.
"""
from __future__ import annotations

import sys

import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

# the graph's state QoS (usm_msgs_py.contract.STATE_QOS): reliable, keep last 10
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE)


def relay(k: int) -> Node:
    node = Node(f"relay_{k}")
    pub = node.create_publisher(Odometry, f"/chain/hop_{k + 1}", QOS)
    node.create_subscription(Odometry, f"/chain/hop_{k}", pub.publish, QOS)
    return node


def main(argv: list[str]) -> int:
    first, last = int(argv[1]), int(argv[2])
    rclpy.init()
    executor = EventsExecutor()
    for k in range(first, last):
        executor.add_node(relay(k))
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.25)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
