"""The floor under the lockstep graph's speed: rclpy and DDS alone, no work.

A chain of ``HOPS`` relay nodes (``rclpy_chain.py``) passes an Odometry message
from ``/chain/hop_0`` to ``/chain/hop_HOPS``; this process sends one and waits for it
to come back, ``ROUND_TRIPS`` times, with the EventsExecutor and the graph's
QoS and transport (UDP, localhost). A lockstep tick is such a chain: the
simulator's state through WLOS, the configuration controller, the dynamic
controller and the allocation back to the simulator. Two layouts, as the
graph's modes: every relay its own process, and all relays in one process.

``rclpy_chain_round_trip_ms`` / ``..._composed_ms``: median round trip;
``rclpy_chain_max_real_time_factor`` / ``..._composed``: the real-time factor a
50 ms control tick could at most reach if a tick cost nothing but this chain;
``rclpy_chain_cpu_ms_per_hop``: CPU time (user + system, all threads) a relay
process spends per message it passes on, with one process per relay.
"""
from __future__ import annotations

import os
import pathlib
import statistics
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from rclpy_chain import QOS  # noqa: E402
from run import Figure  # noqa: E402

from usm_bringup.processes import Processes  # noqa: E402

HOPS = 5
ROUND_TRIPS = 1000
CONTROL_PERIOD = 0.05        # s, the graph's control tick
CHAIN = pathlib.Path(__file__).parent / "rclpy_chain.py"


def measure() -> list[Figure]:
    figures = []
    for suffix, groups in (("", [(k, k + 1) for k in range(HOPS)]), ("_composed", [(0, HOPS)])):
        round_trip, cpu_per_hop = _round_trip(groups)
        figures += [Figure(f"rclpy_chain_round_trip{suffix}_ms", 1e3 * round_trip, "ms"),
                    Figure(f"rclpy_chain_max_real_time_factor{suffix}",
                           CONTROL_PERIOD / round_trip, "sim_s/wall_s")]
        if not suffix:
            figures.append(Figure("rclpy_chain_cpu_ms_per_hop", 1e3 * cpu_per_hop, "ms"))
    return figures


def _round_trip(groups: list[tuple[int, int]]) -> tuple[float, float]:
    """Median s from sending on /chain/hop_0 to receiving on /chain/hop_HOPS, relays in one
    process per (first, last) group; and the relays' CPU s per hop and message."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    logs = tempfile.TemporaryDirectory(prefix="usm_rclpy_floor_")
    relays = Processes(dict(os.environ), pathlib.Path(logs.name))
    for a, b in groups:
        relays.start(pathlib.Path(sys.executable).name, str(CHAIN), str(a), str(b),
                     name=f"relays_{a}_{b}")
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("chain_driver", context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    back: list[int] = []
    node.create_subscription(Odometry, f"/chain/hop_{HOPS}",
                             lambda m: back.append(m.header.stamp.nanosec), QOS)
    pub = node.create_publisher(Odometry, "/chain/hop_0", QOS)

    def send_and_wait(k: int, timeout: float) -> bool:
        msg = Odometry()
        msg.header.stamp.nanosec = k
        pub.publish(msg)
        deadline = time.monotonic() + timeout
        while k not in back and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=timeout)
        return k in back

    try:
        k = 0
        deadline = time.monotonic() + 60.0
        while not send_and_wait(k, 0.5):          # until every hop has matched
            if time.monotonic() > deadline:
                raise RuntimeError("the relay chain did not answer within 60 s")
            k += 1
        cpu_before = sum(relays.cpu_seconds().values())
        samples = []
        for stamp in range(k + 1, k + 1 + ROUND_TRIPS):
            t0 = time.perf_counter()
            if not send_and_wait(stamp, 5.0):
                raise RuntimeError(f"round trip {stamp} lost")
            samples.append(time.perf_counter() - t0)
        cpu = sum(relays.cpu_seconds().values()) - cpu_before
        return statistics.median(samples), cpu / (HOPS * ROUND_TRIPS)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        relays.stop_all()             # SIGINT, SIGKILL after processes.STOP_TIMEOUT
        logs.cleanup()
