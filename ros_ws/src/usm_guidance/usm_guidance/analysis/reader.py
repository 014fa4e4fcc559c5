"""Read a rosbag2 bag (any MCAP or sqlite3 bag rosbags opens) into numpy arrays.

Only the standard topics of the contract are read (``/usm/path_active``,
``/usm/goal_active``, ``/usm/path``, ``/usm/goal``, ``/usm/odom``, ``/usm/joint_states``, ``/usm/thrust``,
``/usm/obstacles``, ``/usm/status``, ``/robot_description``, ``/clock``);
whatever a bag lacks stays empty / None. Times are simulated seconds from the
messages' header stamps (``/clock`` values for the clock), so a bag recorded
with wall-clock or sim-time bag timestamps reads the same. ``until`` drops
every timed sample after that simulated time: the runner passes the tick that
met its stop condition, so the few ticks the simulator made before it was
frozen do not enter the metrics (and two lockstep runs analyse the same
samples).

The path and goal are the ones the guidance accepted (``/usm/path_active``,
``/usm/goal_active``: the last non-empty path, the last goal). A bag without
them (recorded with a topic filter, or before they existed) falls back to the
last ``/usm/path`` that is a valid path (:func:`usm_guidance.wlos.clean_waypoints`)
and the last finite ``/usm/goal``: a message the guidance rejected never
becomes the reference of the metrics. A bag that recorded the topic but no
message on it (the guidance refused every path or goal) has no reference. Messages are the
rosbags dataclasses; the conversions of :mod:`usm_msgs_py.convert` only read
attributes, so they apply to them unchanged.

No rclpy: this runs offline.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usm_msgs_py import contract, convert
from usm_msgs_py.bag import bag_info, read_bag
from usm_msgs_py.scenario import Obstacle

from ..wlos import PathError, clean_waypoints

_NS = 1e-9


@dataclass
class Series:
    """Samples of a JointState-like topic: times (s), names, values (K x n)."""
    t: np.ndarray
    names: list[str]
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class StatusSample:
    t: float                      # s, header stamp of the DiagnosticArray
    name: str                     # node name
    values: dict[str, str]


@dataclass
class RunData:
    """Everything the analysis needs from one bag."""
    topics: dict[str, str] = field(default_factory=dict)       # topic -> type in the bag
    waypoints: np.ndarray | None = None                        # N x 3, the accepted path
    goal: np.ndarray | None = None                             # 3, the accepted goal
    urdf: str | None = None
    obstacles: tuple[Obstacle, ...] | None = None              # None: no /usm/obstacles
    odom_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    base_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    base_quat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    joints: Series | None = None                               # positions
    thrust: Series | None = None                               # efforts, N
    status: list[StatusSample] = field(default_factory=list)
    clock: np.ndarray = field(default_factory=lambda: np.zeros(0))        # s, simulated
    clock_log: np.ndarray = field(default_factory=lambda: np.zeros(0))    # s, bag timestamps

    def status_of(self, node: str) -> list[StatusSample]:
        return [s for s in self.status if s.name == node]


def _stamp(msg) -> float:
    return convert.time_from_msg(msg.header.stamp) * _NS


_TIMED = {contract.ODOM, contract.JOINT_STATES, contract.THRUST, contract.STATUS}


def _after(topic: str, msg, until_ns: int) -> bool:
    """True for a timed sample (state, thrust, status, clock) stamped after ``until_ns``."""
    if topic == contract.CLOCK:
        return convert.time_from_msg(msg.clock) > until_ns
    return topic in _TIMED and convert.time_from_msg(msg.header.stamp) > until_ns


def _series(t: list[float], names: list[list[str]], values: list[list[float]]) -> Series | None:
    """Samples with one consistent name set (the first message's; others are re-ordered),
    one per stamp, in time order."""
    if not t:
        return None
    reference = names[0]
    rows, times = [], []
    for ti, n, v in zip(t, names, values):
        if len(v) != len(n):
            continue
        lookup = dict(zip(n, v))
        if all(name in lookup for name in reference):
            rows.append([lookup[name] for name in reference])
            times.append(ti)
    keep = _one_per_stamp(times)
    values = np.array(rows, dtype=float).reshape(-1, len(reference))[keep]
    return Series(np.array(times)[keep], list(reference), values)


def _one_per_stamp(t: list[float]) -> np.ndarray:
    """Indices that put samples in time order, keeping the first of each stamp.

    In lockstep the simulator re-publishes the t_0 state until every
    controller has answered it; how often depends on start-up timing. One
    sample per stamp keeps the metrics of two runs identical to the last bit.
    """
    order = np.argsort(t, kind="stable")
    ordered = np.asarray(t, dtype=float)[order]
    return order[np.concatenate([[True], np.diff(ordered) > 0.0])] if len(order) else order


def read_run(bag: str | Path, until: float | None = None) -> RunData:
    """All standard topics of ``bag`` as arrays; timed samples up to ``until`` (s) only."""
    data = RunData()
    until_ns = None if until is None else round(until / _NS)
    odom_t, pos, quat = [], [], []
    joint_t, joint_names, joint_pos = [], [], []
    thrust_t, thrust_names, thrust_eff = [], [], []
    clock, clock_log = [], []
    sent_path = sent_goal = active_path = active_goal = None
    wanted = {contract.PATH, contract.GOAL, contract.PATH_ACTIVE, contract.GOAL_ACTIVE,
              contract.ODOM, contract.JOINT_STATES, contract.THRUST, contract.OBSTACLES,
              contract.STATUS, contract.ROBOT_DESCRIPTION, contract.CLOCK}
    for m in read_bag(bag, wanted):
        data.topics[m.topic] = m.msgtype
        msg = m.msg
        if until_ns is not None and _after(m.topic, msg, until_ns):
            continue
        if m.topic == contract.ODOM:
            p, q, _ = convert.odometry_from_msg(msg)
            odom_t.append(_stamp(msg))
            pos.append(p)
            quat.append(q)
        elif m.topic == contract.JOINT_STATES:
            joint_t.append(_stamp(msg))
            joint_names.append(list(msg.name))
            joint_pos.append(list(msg.position))
        elif m.topic == contract.THRUST:
            thrust_t.append(_stamp(msg))
            thrust_names.append(list(msg.name))
            thrust_eff.append(list(msg.effort))
        elif m.topic == contract.CLOCK:
            clock.append(convert.time_from_msg(msg.clock) * _NS)
            clock_log.append(m.log_time * _NS)
        elif m.topic == contract.PATH_ACTIVE:
            waypoints = convert.path_from_msg(msg)
            active_path = waypoints if len(waypoints) else active_path
        elif m.topic == contract.GOAL_ACTIVE:
            active_goal = convert.vector3_from_msg(msg.point)
        elif m.topic == contract.PATH:
            sent_path = _valid_path(convert.path_from_msg(msg), sent_path)
        elif m.topic == contract.GOAL:
            goal = convert.vector3_from_msg(msg.point)
            sent_goal = goal if np.all(np.isfinite(goal)) else sent_goal
        elif m.topic == contract.ROBOT_DESCRIPTION:
            data.urdf = msg.data
        elif m.topic == contract.OBSTACLES:
            data.obstacles = convert.obstacles_from_markers(msg)
        elif m.topic == contract.STATUS:
            t = _stamp(msg)
            for status in msg.status:
                data.status.append(StatusSample(t, status.name,
                                                {kv.key: kv.value for kv in status.values}))
    if odom_t:
        order = _one_per_stamp(odom_t)
        data.odom_t = np.array(odom_t)[order]
        data.base_position = np.array(pos)[order]
        data.base_quat = np.array(quat)[order]
    data.joints = _series(joint_t, joint_names, joint_pos)
    data.thrust = _series(thrust_t, thrust_names, thrust_eff)
    data.clock = np.array(clock)
    data.clock_log = np.array(clock_log)
    recorded = {t.name for t in bag_info(bag)}           # also topics with no message
    data.waypoints = active_path if contract.PATH_ACTIVE in recorded else sent_path
    data.goal = active_goal if contract.GOAL_ACTIVE in recorded else sent_goal
    return data


def _valid_path(waypoints: np.ndarray, previous: np.ndarray | None) -> np.ndarray | None:
    """``waypoints`` if the guidance would accept them as a path, else ``previous``."""
    try:
        return clean_waypoints(waypoints)
    except PathError:
        return previous
