"""``usm_status [NODE ...] [--count N]``: watch ``/usm/status`` of a running graph.

Prints one line per status message, ``t_sim node LEVEL: message  key=value ...``,
of the named nodes (all when none are named), like a compact
``ros2 topic echo /usm/status`` that needs no ROS install. ``--count N``
exits after N lines (exit code 0), ``--timeout S`` after S wall seconds without
one (exit code 1). Ctrl-C stops it.
"""
from __future__ import annotations

import argparse
import sys
import time

from .stop_watchdog import arm_stop_watchdog

_LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def status_line(t_sim: float, name: str, level: int, message: str,
                values: list[tuple[str, str]]) -> str:
    pairs = "  ".join(f"{k}={v}" for k, v in values)
    return f"{t_sim:10.2f} {name} {_LEVELS.get(level, str(level))}: {message}  {pairs}".rstrip()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="status.sh", description=__doc__.split("\n\n")[0])
    p.add_argument("nodes", nargs="*", help="node names to show (default: all)")
    p.add_argument("--count", type=int, default=0, help="exit after this many lines (0: never)")
    p.add_argument("--timeout", type=float, default=0.0,
                   help="exit (code 1) after this many wall seconds without a status (0: never)")
    args = p.parse_args(argv)
    if args.count < 0 or not args.timeout >= 0.0:
        p.error("--count and --timeout must be >= 0")

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from . import contract
    from .convert import time_from_msg

    rclpy.init()
    arm_stop_watchdog(1.5, "status.sh")
    node = rclpy.create_node("usm_status")
    printed, last = 0, time.monotonic()

    def on_status(msg: DiagnosticArray) -> None:
        nonlocal printed, last
        last = time.monotonic()
        for status in msg.status:
            if args.nodes and status.name not in args.nodes:
                continue
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            print(status_line(time_from_msg(msg.header.stamp) * 1e-9, status.name, level,
                              status.message, [(kv.key, kv.value) for kv in status.values]),
                  flush=True)
            printed += 1

    node.create_subscription(DiagnosticArray, contract.STATUS, on_status, contract.STATUS_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    try:
        while rclpy.ok() and not (args.count and printed >= args.count):
            executor.spin_once(timeout_sec=0.1)
            if args.timeout and time.monotonic() - last > args.timeout:
                print(f"status.sh: no /usm/status within {args.timeout:g} s", file=sys.stderr)
                code = 1
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code
