"""Conversions between numpy arrays and the standard ROS 2 messages of the graph.

Conventions: positions in m, quaternions as numpy ``[x, y, z, w]`` (scipy and
ROS order), time stamps as integer nanoseconds (exact, so lockstep stamps can
be compared with ``==``). Odometry carries the pose in ``world`` and the twist
in ``base_link`` (body-fixed, eq. 2.4).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (
    Point,
    PointStamped,
    Pose,
    PoseStamped,
    Quaternion,
    Twist,
    TwistStamped,
    Vector3,
    Vector3Stamped,
    Wrench,
    WrenchStamped,
)
from nav_msgs.msg import Odometry, Path
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from .contract import BASE_FRAME, WORLD_FRAME
from .limits import MAX_COORDINATE, MAX_OBSTACLE_SIZE
from .scenario import Obstacle, Primitive

_NS = 1_000_000_000


# -- time ------------------------------------------------------------------------
def time_to_msg(t_ns: int) -> Time:
    return Time(sec=int(t_ns // _NS), nanosec=int(t_ns % _NS))


def time_from_msg(stamp: Time) -> int:
    """Stamp as integer nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def header(t_ns: int, frame_id: str) -> Header:
    return Header(stamp=time_to_msg(t_ns), frame_id=frame_id)


# -- geometry ------------------------------------------------------------------------
def vector3_to_msg(v: Sequence[float]) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def vector3_from_msg(msg: Vector3 | Point) -> np.ndarray:
    return np.array([msg.x, msg.y, msg.z])


def point_to_msg(p: Sequence[float]) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def quaternion_to_msg(q_xyzw: Sequence[float]) -> Quaternion:
    return Quaternion(x=float(q_xyzw[0]), y=float(q_xyzw[1]), z=float(q_xyzw[2]),
                      w=float(q_xyzw[3]))


def quaternion_from_msg(msg: Quaternion) -> np.ndarray:
    return np.array([msg.x, msg.y, msg.z, msg.w])


def pose_to_msg(position: Sequence[float], quat_xyzw: Sequence[float]) -> Pose:
    return Pose(position=point_to_msg(position), orientation=quaternion_to_msg(quat_xyzw))


def pose_from_msg(msg: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(position, quaternion [x, y, z, w])."""
    return vector3_from_msg(msg.position), quaternion_from_msg(msg.orientation)


def point_stamped_to_msg(t_ns: int, p: Sequence[float], frame_id: str = WORLD_FRAME) -> PointStamped:
    """E.g. the goal on ``/usm/goal``."""
    return PointStamped(header=header(t_ns, frame_id), point=point_to_msg(p))


def point_stamped_from_msg(msg: PointStamped) -> tuple[int, np.ndarray]:
    """(stamp ns, point)."""
    return time_from_msg(msg.header.stamp), vector3_from_msg(msg.point)


def vector3_stamped_to_msg(t_ns: int, v: Sequence[float],
                           frame_id: str = BASE_FRAME) -> Vector3Stamped:
    """E.g. the LOS vector on ``/usm/los``."""
    return Vector3Stamped(header=header(t_ns, frame_id), vector=vector3_to_msg(v))


def vector3_stamped_from_msg(msg: Vector3Stamped) -> tuple[int, np.ndarray]:
    """(stamp ns, vector)."""
    return time_from_msg(msg.header.stamp), vector3_from_msg(msg.vector)


def twist_to_msg(twist: Sequence[float]) -> Twist:
    """From a 6-vector [v; w]."""
    return Twist(linear=vector3_to_msg(twist[:3]), angular=vector3_to_msg(twist[3:6]))


def twist_from_msg(msg: Twist) -> np.ndarray:
    """6-vector [v; w]."""
    return np.concatenate([vector3_from_msg(msg.linear), vector3_from_msg(msg.angular)])


def twist_stamped_to_msg(t_ns: int, twist: Sequence[float], frame_id: str = BASE_FRAME) -> TwistStamped:
    return TwistStamped(header=header(t_ns, frame_id), twist=twist_to_msg(twist))


def wrench_to_msg(wrench: Sequence[float]) -> Wrench:
    """From a 6-vector [force; torque]."""
    return Wrench(force=vector3_to_msg(wrench[:3]), torque=vector3_to_msg(wrench[3:6]))


def wrench_from_msg(msg: Wrench) -> np.ndarray:
    return np.concatenate([vector3_from_msg(msg.force), vector3_from_msg(msg.torque)])


def wrench_stamped_to_msg(t_ns: int, wrench: Sequence[float],
                          frame_id: str = BASE_FRAME) -> WrenchStamped:
    return WrenchStamped(header=header(t_ns, frame_id), wrench=wrench_to_msg(wrench))


# -- odometry -----------------------------------------------------------------------------
def odometry_to_msg(t_ns: int, position: Sequence[float], quat_xyzw: Sequence[float],
                    twist_body: Sequence[float]) -> Odometry:
    """Pose of base_link in world; twist [v_b; w_b] in base_link (eq. 2.4)."""
    msg = Odometry(header=header(t_ns, WORLD_FRAME), child_frame_id=BASE_FRAME)
    msg.pose.pose = pose_to_msg(position, quat_xyzw)
    msg.twist.twist = twist_to_msg(twist_body)
    return msg


def odometry_from_msg(msg: Odometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, quaternion [x, y, z, w], body twist [v_b; w_b])."""
    position, quat = pose_from_msg(msg.pose.pose)
    return position, quat, twist_from_msg(msg.twist.twist)


# -- joint states (also thrust: name = thruster, effort = N) ----------------------------------
def joint_state_to_msg(t_ns: int, names: Sequence[str], position: Sequence[float] | None = None,
                       velocity: Sequence[float] | None = None,
                       effort: Sequence[float] | None = None) -> JointState:
    msg = JointState(header=header(t_ns, ""), name=list(names))
    for field, values in (("position", position), ("velocity", velocity), ("effort", effort)):
        if values is not None:
            setattr(msg, field, [float(x) for x in values])
    return msg


def joint_state_from_msg(msg: JointState) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """(names, position, velocity, effort); absent fields are empty arrays."""
    return (list(msg.name), np.asarray(msg.position, dtype=float),
            np.asarray(msg.velocity, dtype=float), np.asarray(msg.effort, dtype=float))


def joint_state_ordered(msg: JointState, names: Sequence[str], field: str = "position") -> np.ndarray:
    """Values of ``field`` ("position", "velocity" or "effort") in the order of ``names``.

    The message may list its names in any order (and more names than asked
    for). Raises ValueError when a name is missing, the field's length does
    not match ``msg.name``, or a value is not finite.
    """
    values = getattr(msg, field)
    if len(values) != len(msg.name):
        raise ValueError(f"JointState.{field} has {len(values)} values for {len(msg.name)} names")
    index = {name: k for k, name in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        raise ValueError(f"JointState lacks {missing} (has {list(msg.name)})")
    out = np.array([values[index[n]] for n in names], dtype=float)
    if not np.all(np.isfinite(out)):
        raise ValueError(f"JointState.{field} has non-finite values")
    return out


# -- status -----------------------------------------------------------------------------------
def status_array(node_name: str, t_ns: int, values: Mapping[str, str], message: str,
                 level: bytes = DiagnosticStatus.OK, hardware_id: str = "") -> DiagnosticArray:
    """``/usm/status`` message: one DiagnosticStatus named ``node_name``, stamped ``t_ns``."""
    status = DiagnosticStatus(level=level, name=node_name, message=message,
                              hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=v) for k, v in values.items()])
    return DiagnosticArray(header=header(t_ns, ""), status=[status])


# -- path -------------------------------------------------------------------------------------
def path_to_msg(t_ns: int, waypoints: np.ndarray) -> Path:
    """Waypoints (N x 3, world) as a nav_msgs/Path with identity orientations."""
    msg = Path(header=header(t_ns, WORLD_FRAME))
    for w in np.asarray(waypoints, dtype=float):
        msg.poses.append(PoseStamped(header=header(t_ns, WORLD_FRAME),
                                     pose=pose_to_msg(w, [0.0, 0.0, 0.0, 1.0])))
    return msg


def path_from_msg(msg: Path) -> np.ndarray:
    """Waypoints as an N x 3 array (N may be 0)."""
    return np.array([vector3_from_msg(p.pose.position) for p in msg.poses]).reshape(-1, 3)


# -- obstacles ----------------------------------------------------------------------------------
_MARKER_TYPE = {"cylinder": Marker.CYLINDER, "box": Marker.CUBE, "sphere": Marker.SPHERE}
_PRIMITIVE_TYPE = {v: k for k, v in _MARKER_TYPE.items()}


def obstacles_to_markers(obstacles: Sequence[Obstacle], t_ns: int = 0) -> MarkerArray:
    """One marker per primitive; the parts of obstacle k share ``ns="obstacle_k"``.

    Cylinder: scale = (2r, 2r, length), axis along the marker's z. Box: scale =
    size. Sphere: scale = (2r, 2r, 2r). ``text`` says whether k is a compound.
    """
    out = MarkerArray()
    for k, obstacle in enumerate(obstacles):
        for j, part in enumerate(obstacle.parts):
            m = Marker(header=header(t_ns, WORLD_FRAME), ns=f"obstacle_{k}", id=j,
                       type=_MARKER_TYPE[part.type], action=Marker.ADD,
                       text="compound" if obstacle.compound else "")
            quat = Rotation.from_euler("xyz", part.rpy).as_quat()
            m.pose = pose_to_msg(part.position, quat)
            if part.type == "cylinder":
                m.scale = Vector3(x=2 * part.radius, y=2 * part.radius, z=part.length)
            elif part.type == "box":
                m.scale = vector3_to_msg(part.size)
            else:
                m.scale = Vector3(x=2 * part.radius, y=2 * part.radius, z=2 * part.radius)
            m.color.r, m.color.g, m.color.b, m.color.a = 0.5, 0.5, 0.6, 0.8
            out.markers.append(m)
    return out


def obstacles_from_markers(msg: MarkerArray) -> tuple[Obstacle, ...]:
    """Inverse of :func:`obstacles_to_markers`, with plain Python floats.

    Markers are grouped into obstacles by ``ns`` (in order of first
    appearance) and ordered by ``id`` within one; markers whose action is not
    ADD are skipped. ``rpy`` comes back as an equivalent rotation (extrinsic
    x-y-z), not necessarily the same three angles. Raises ValueError on a
    marker type that is not a cylinder, cube or sphere, on non-finite numbers,
    on non-positive sizes and beyond the bounds of :mod:`.limits`.
    """
    groups: dict[str, list[Marker]] = {}
    for m in msg.markers:
        if m.action != Marker.ADD:
            continue
        if m.type not in _PRIMITIVE_TYPE:
            raise ValueError(f"marker {m.ns}/{m.id}: unsupported type {m.type}")
        groups.setdefault(m.ns, []).append(m)
    obstacles = []
    for markers in groups.values():
        parts = []
        for m in sorted(markers, key=lambda m: m.id):
            position, quat = pose_from_msg(m.pose)
            scale = vector3_from_msg(m.scale)
            if not finite(position, quat, scale):
                raise ValueError(f"marker {m.ns}/{m.id}: non-finite pose or scale")
            if np.any(scale <= 0.0) or np.linalg.norm(quat) < 1e-9:
                raise ValueError(f"marker {m.ns}/{m.id}: scale must be > 0 and the "
                                 f"quaternion non-zero")
            if np.any(np.abs(position) > MAX_COORDINATE) or np.any(scale > 2 * MAX_OBSTACLE_SIZE):
                raise ValueError(f"marker {m.ns}/{m.id}: position beyond +-{MAX_COORDINATE:g} m "
                                 f"or scale beyond {2 * MAX_OBSTACLE_SIZE:g} m")
            kind = _PRIMITIVE_TYPE[m.type]
            xyz = _floats(position)
            rpy = _floats(Rotation.from_quat(quat).as_euler("xyz"))
            if kind == "cylinder":
                part = Primitive("cylinder", xyz, rpy, radius=float(scale[0]) / 2.0,
                                 length=float(scale[2]))
            elif kind == "box":
                part = Primitive("box", xyz, rpy, size=_floats(scale))
            else:
                part = Primitive("sphere", xyz, (0.0, 0.0, 0.0), radius=float(scale[0]) / 2.0)
            parts.append(part)
        compound = any(m.text == "compound" for m in markers) or len(parts) > 1
        obstacles.append(Obstacle(parts=tuple(parts), compound=compound))
    return tuple(obstacles)


def _floats(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def finite(*arrays: np.ndarray) -> bool:
    """True when every number in every array is finite (no NaN, no inf)."""
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)
