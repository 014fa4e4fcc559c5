"""``usm_send_path`` and ``usm_send_goal``: give a running graph a path or a goal.

    usm_send_path FILE.yaml                 # {waypoints: [[x, y, z], ...], speed: 0.5}
    usm_send_path 0,0,-2 10,0,-2 10,10,-2   # inline waypoints "x,y,z"
    usm_send_path --stop                    # an empty path: the robot stops and holds
    usm_send_goal X Y Z

Like ``ros2 topic pub --once``: the message is published transient-local
(LATCHED_QOS, so WLOS / the CA planner get it even if they start later while
this process still runs), then the command waits until ``--subscribers``
subscribers (default 1) matched (or ``--timeout`` seconds) and a little
longer so the reliable transport delivers it, and exits, saying what it sent
and to how many subscribers. Exit code 0 when they matched, 1 otherwise, 2 on
a bad argument. Whether the guidance accepted it shows on
``/usm/path_active`` / ``/usm/goal_active``, which the guidance re-publishes
latched, so a recorder started before or after this command records it.

A path file's ``speed`` or ``--speed`` (which wins) is the guidance's surge
speed: nav_msgs/Path has no speed field, so it is set as WLOS's
``surge_speed`` parameter through its ``set_parameters`` service, as
``ros2 param set /wlos_guidance surge_speed V`` would.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from usm_msgs_py.cli_types import count, seconds
from usm_msgs_py.limits import MAX_COORDINATE
from usm_msgs_py.scenario import ScenarioError, _path, parse_yaml


def parse_waypoints(items: list[str]) -> tuple[np.ndarray, float | None]:
    """Waypoints from one YAML file or from inline ``x,y,z`` triples; (N x 3, speed)."""
    if len(items) == 1 and Path(items[0]).suffix in (".yaml", ".yml"):
        try:
            data = parse_yaml(Path(items[0]).read_text())
        except UnicodeDecodeError:
            raise ScenarioError(f"{items[0]}: not a text (UTF-8) file") from None
        except IsADirectoryError:
            raise ScenarioError(f"{items[0]}: is a folder, not a path file") from None
        except OSError as exc:
            raise ScenarioError(f"{items[0]}: cannot read: {exc.strerror}") from None
        if isinstance(data, dict) and "path" in data:
            data = data["path"]           # a scenario file: use its path
        if isinstance(data, list):
            data = {"waypoints": data}
        spec = _path(data, "path")
        return np.array(spec.waypoints), (spec.speed if "speed" in data else None)
    rows = []
    for i, item in enumerate(items):
        parts = item.split(",")
        try:
            row = [float(x) for x in parts]
        except ValueError:
            raise ScenarioError(f"waypoint {i + 1} {item!r}: expected x,y,z numbers") from None
        if len(row) != 3:
            raise ScenarioError(f"waypoint {i + 1} {item!r}: expected 3 numbers x,y,z")
        rows.append(row)
    spec = _path({"waypoints": rows}, "path")      # same checks as a scenario's path
    return np.array(spec.waypoints), None


def _publish_latched(topic: str, msg_type: type, msg: object, timeout: float, subscribers: int,
                     speed: float | None = None) -> tuple[int, str | None]:
    """Publish latched, wait for ``subscribers`` matches; (subscribers matched, error
    setting the speed)."""
    import rclpy
    from rclpy.context import Context

    from usm_msgs_py.contract import LATCHED_QOS, WLOS_NODE
    from usm_msgs_py.node_tools import set_remote_parameter

    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("usm_send", context=context)
        speed_error = (None if speed is None else
                       set_remote_parameter(node, WLOS_NODE, "surge_speed", float(speed), timeout))
        pub = node.create_publisher(msg_type, topic, LATCHED_QOS)
        pub.publish(msg)
        deadline = time.monotonic() + timeout
        while pub.get_subscription_count() < subscribers and time.monotonic() < deadline:
            time.sleep(0.05)
        matched = pub.get_subscription_count()
        if matched >= subscribers:
            time.sleep(0.5)             # let the reliable transport deliver it
        node.destroy_node()
        return matched, speed_error
    finally:
        rclpy.try_shutdown(context=context)


def _add_wait_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--subscribers", type=count, default=1,
                        help="wait until this many subscribers matched (default 1)")
    parser.add_argument("--timeout", type=seconds, default=10.0,
                        help="s to wait for the subscribers")




def _delivery(matched: int, args: argparse.Namespace) -> str:
    """"to 2 subscribers", or why not all that were asked for matched."""
    told = f"to {matched} subscriber{'s' if matched != 1 else ''}"
    if matched >= args.subscribers:
        return told
    return f"{told}; {args.subscribers} wanted within {args.timeout:g} s"


def send_path_main(argv: list[str] | None = None) -> int:
    from nav_msgs.msg import Path as PathMsg

    from usm_msgs_py import contract, convert
    p = argparse.ArgumentParser(prog="send_path.sh", description="Publish a waypoint path on "
                                f"{contract.PATH} (latched).")
    p.add_argument("waypoints", nargs="*", help="a YAML file, or inline waypoints x,y,z x,y,z ...")
    p.add_argument("--stop", action="store_true",
                   help="send a path with no poses: the guidance stops the robot and holds it there")
    p.add_argument("--speed", type=float, default=None,
                   help="surge speed along the path, m/s (sets wlos_guidance's surge_speed)")
    _add_wait_arguments(p)
    args = p.parse_args(argv)
    if args.stop == bool(args.waypoints):
        p.print_usage(sys.stderr)
        print("send_path: give waypoints or --stop (not both)", file=sys.stderr)
        return 2
    try:
        waypoints, speed = (np.zeros((0, 3)), None) if args.stop else parse_waypoints(args.waypoints)
    except (ScenarioError, OSError, yaml.YAMLError) as exc:
        print(f"send_path: {exc}", file=sys.stderr)
        return 2
    speed = args.speed if args.speed is not None else speed
    if speed is not None and not (np.isfinite(speed) and speed > 0):
        print(f"send_path: --speed must be > 0, got {speed}", file=sys.stderr)
        return 2
    msg = convert.path_to_msg(0, waypoints)
    matched, speed_error = _publish_latched(contract.PATH, PathMsg, msg, args.timeout,
                                            args.subscribers, speed)
    what = "an empty path (stop and hold)" if args.stop else (
        f"{len(waypoints)} waypoints {waypoints[0].tolist()} ... {waypoints[-1].tolist()}")
    print(f"send_path: sent {what} on {contract.PATH} {_delivery(matched, args)}")
    if speed is not None:
        print(f"send_path: surge_speed {speed:g} m/s: " + (speed_error or "set"))
    return 0 if matched >= args.subscribers and speed_error is None else 1


def send_goal_main(argv: list[str] | None = None) -> int:
    from geometry_msgs.msg import PointStamped

    from usm_msgs_py import contract, convert
    p = argparse.ArgumentParser(prog="send_goal.sh", description="Publish an end-effector goal on "
                                f"{contract.GOAL} (latched).")
    for axis in "xyz":
        p.add_argument(axis, type=float, help=f"goal {axis} in world, m")
    _add_wait_arguments(p)
    args = p.parse_args(argv)
    goal = [args.x, args.y, args.z]
    if not np.all(np.isfinite(goal)) or np.any(np.abs(goal) > MAX_COORDINATE):
        p.print_usage(sys.stderr)
        print(f"send_goal: the goal must be finite and within +-{MAX_COORDINATE:g} m, "
              f"got {goal}", file=sys.stderr)
        return 2
    msg = PointStamped(header=convert.header(0, contract.WORLD_FRAME),
                       point=convert.point_to_msg(goal))
    matched, _ = _publish_latched(contract.GOAL, PointStamped, msg, args.timeout, args.subscribers)
    print(f"send_goal: sent {goal} on {contract.GOAL} {_delivery(matched, args)}")
    return 0 if matched >= args.subscribers else 1
