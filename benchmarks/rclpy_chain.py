"""Relay nodes for ``bench_rclpy_floor``: each takes ``/chain/hop_K`` and publishes the same
Odometry on ``/chain/hop_K+1``, on rclpy's EventsExecutor, run as every graph node is run.

    python rclpy_chain.py FIRST LAST     # relays FIRST..LAST-1 in this one process

No work at all in the callbacks: what a hop costs here is rclpy and DDS alone.
"""
from __future__ import annotations

import sys
from functools import partial

from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from usm_msgs_py.node_tools import run_nodes

# the graph's state QoS (usm_msgs_py.contract.STATE_QOS): reliable, keep last 10
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE)


def relay(k: int) -> Node:
    node = Node(f"relay_{k}")
    pub = node.create_publisher(Odometry, f"/chain/hop_{k + 1}", QOS)
    node.create_subscription(Odometry, f"/chain/hop_{k}", pub.publish, QOS)
    return node


def main(argv: list[str]) -> int:
    """Relays FIRST..LAST-1 on one executor until SIGINT, as every graph node runs
    (usm_msgs_py.node_tools.run_nodes)."""
    first, last = int(argv[1]), int(argv[2])
    return run_nodes([partial(relay, k) for k in range(first, last)], argv[:1])


if __name__ == "__main__":
    sys.exit(main(sys.argv))
