"""The robot description: one source from which the MJCF and the URDF are made.

A :class:`RobotDescription` is loaded from YAML (``robots/usm9.yaml`` is the
default, resembling the thesis's robot). Conventions (section 2.1.1):

* links are numbered 0 (tail) .. n (head); link i is a solid cylinder of
  length ``link_lengths[i]`` and radius ``radius`` whose frame sits at its
  centre of mass with x along the body towards the head;
* joint i (1 .. n) connects link i-1 and link i at their common end; its angle
  q_i is the rotation of link i relative to link i-1 about the joint axis
  (y = pitch, z = yaw) of link i-1's frame;
* the base frame ``base_link`` is the frame of link ``base_link`` (the centre
  link, section 4.1); the end-effector frame ``end_effector`` is at the tip of
  the head link and the rear frame ``rear`` at the end of the tail link;
* the joint frame ``joint_i_frame`` sits at the centre of joint i (section
  2.1.1) and moves with the link farther from the base;
* thruster j applies its force along the x axis of its frame F_{t_j}
  (section 2.1.1), placed by ``position`` and ``rpy`` (roll-pitch-yaw about
  the fixed x, y, z axes, as in URDF) in its link's frame; CAPs are points
  given in their link's frame.

Each link is neutrally buoyant: its mass is the fluid density times its volume.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from usm_msgs_py.limits import MAX_ANGLE, out_of_bound
from usm_msgs_py.scenario import Scenario, ScenarioError, parse_yaml

from .strip_theory import StripCoefficients

DRAG_MODELS = ("strip", "ellipsoid")
# What is physical for a swimming manipulator (the USM is 1.5 m long, 0.18 m across):
MAX_LENGTH = 5.0         # m, a link, the radius, a thruster's or CAP's offset on its link
MAX_DENSITY = 2000.0     # kg/m^3, the fluid (sea water 1025, dense brine about 1200)
MAX_JOINT_RATE = 10.0    # rad/s, a joint's velocity limit
MAX_EFFORT = 1.0e4       # N or N m, a joint's effort limit, a thruster's maximum thrust


class DescriptionError(ValueError):
    """A robot description field is invalid; the message names the field."""


@dataclass(frozen=True)
class JointSpec:
    axis: str            # "y" (pitch) or "z" (yaw), in the frame of link i-1
    lower: float         # rad
    upper: float         # rad
    velocity: float      # rad/s, limit of |qdot|
    effort: float        # N m, limit of the joint servo torque


@dataclass(frozen=True)
class ThrusterSpec:
    name: str
    link: int
    position: tuple[float, float, float]   # m, in the link frame
    rpy: tuple[float, float, float]        # rad, thruster frame in link frame
    max_thrust: float                      # N, symmetric saturation


@dataclass(frozen=True)
class CapSpec:
    name: str
    link: int
    position: tuple[float, float, float]   # m, in the link frame


@dataclass(frozen=True)
class RobotDescription:
    radius: float
    link_lengths: tuple[float, ...]
    base_link: int
    fluid_density: float
    joints: tuple[JointSpec, ...]
    thrusters: tuple[ThrusterSpec, ...]
    caps: tuple[CapSpec, ...]
    drag_model: str                    # "strip" (strip theory) or "ellipsoid" (MuJoCo's)
    strip: StripCoefficients           # coefficients of the strip model

    # -- derived geometry ---------------------------------------------------
    @property
    def n_links(self) -> int:
        return len(self.link_lengths)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> list[str]:
        """Canonical joint order, joint_1 .. joint_n (tail to head)."""
        return [joint_name(i) for i in range(1, self.n_joints + 1)]

    @property
    def thruster_names(self) -> list[str]:
        return [t.name for t in self.thrusters]

    @property
    def total_length(self) -> float:
        return float(sum(self.link_lengths))

    def link_mass(self, i: int) -> float:
        """Mass of link i, kg: neutrally buoyant solid cylinder."""
        return self.fluid_density * math.pi * self.radius**2 * self.link_lengths[i]

    def link_inertia(self, i: int) -> tuple[float, float, float]:
        """Principal moments (Ixx, Iyy, Izz) of link i about its COM, kg m^2."""
        m, r, length = self.link_mass(i), self.radius, self.link_lengths[i]
        transverse = m * (3.0 * r**2 + length**2) / 12.0
        return (0.5 * m * r**2, transverse, transverse)

    @property
    def total_mass(self) -> float:
        return sum(self.link_mass(i) for i in range(self.n_links))

    def link_centres_straight(self) -> np.ndarray:
        """x of each link's COM in base_link when all joints are zero, (n+1,)."""
        ends = np.concatenate([[0.0], np.cumsum(self.link_lengths)])
        centres = 0.5 * (ends[:-1] + ends[1:])
        return centres - centres[self.base_link]

    def joint_positions_straight(self) -> np.ndarray:
        """x of each joint (1..n) in base_link when all joints are zero, (n,)."""
        c, lengths = self.link_centres_straight(), np.asarray(self.link_lengths)
        return c[1:] - 0.5 * lengths[1:]

    def point_in_base_straight(self, link: int, position) -> np.ndarray:
        """A point given in link ``link``'s frame, in base_link, all joints zero
        (every link frame is then base_link shifted along x)."""
        return np.array([self.link_centres_straight()[link], 0.0, 0.0]) + np.asarray(position, float)

    def thruster_direction(self, j: int) -> np.ndarray:
        """Unit thrust direction of thruster j (its frame's x axis, section
        2.1.1) in its link's frame; in base_link too when straight."""
        return Rotation.from_euler("xyz", self.thrusters[j].rpy).as_matrix()[:, 0]

    def thruster_matrix_straight(self) -> np.ndarray:
        """T(q = 0), 6 x m (eqs. 3.10-3.12), from the description alone:
        column j = [d_j; p_j x d_j] with p_j, d_j the thruster's position and
        direction in base_link. (UsmKinematics.thruster_matrix gives T(q) for
        any q; the tests check both agree.)"""
        columns = []
        for j, t in enumerate(self.thrusters):
            d = self.thruster_direction(j)
            p = self.point_in_base_straight(t.link, t.position)
            columns.append(np.concatenate([d, np.cross(p, d)]))
        return np.column_stack(columns) if columns else np.zeros((6, 0))


def joint_name(i: int) -> str:
    """Name of joint i (1-based), the joint between link i-1 and link i."""
    return f"joint_{i}"


def link_name(i: int) -> str:
    return f"link_{i}"


def joint_frame_name(i: int) -> str:
    """Frame at the centre of joint i, fixed to the link farther from the base."""
    return f"joint_{i}_frame"


BASE_FRAME = "base_link"
END_EFFECTOR_FRAME = "end_effector"
REAR_FRAME = "rear"


# -- loading -------------------------------------------------------------------
def default_description_path() -> Path:
    return Path(str(resources.files("usm_sim") / "robots" / "usm9.yaml"))


def load_description(path: str | Path | None = None,
                     overrides: dict[str, Any] | None = None) -> RobotDescription:
    """Load a description from YAML (default: the shipped ``usm9.yaml``).

    ``overrides`` (the scenario's ``robot:`` mapping) replaces top-level keys of
    the file, e.g. ``{"radius": 0.1}`` or a whole ``thrusters`` list; a
    ``hydrodynamics`` mapping replaces only the keys it names, e.g.
    ``{"hydrodynamics": {"drag": "ellipsoid"}}``.
    """
    source = Path(path) if path is not None else default_description_path()
    try:
        raw = parse_yaml(source.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError, ScenarioError) as exc:
        raise DescriptionError(f"{source}: cannot read robot description: {exc}") from exc
    if not isinstance(raw, dict):
        raise DescriptionError(f"{source}: must be a mapping, got {type(raw).__name__}")
    data = copy.deepcopy(raw)
    if overrides:
        if not isinstance(overrides, dict):
            raise DescriptionError(f"robot: must be a mapping, got {type(overrides).__name__}")
        overrides = copy.deepcopy(overrides)
        water = overrides.get("hydrodynamics")
        if isinstance(water, dict) and isinstance(data.get("hydrodynamics"), dict):
            overrides["hydrodynamics"] = {**data["hydrodynamics"], **water}
        data.update(overrides)
    if path is None:
        return description_from_dict(data)
    try:
        return description_from_dict(data)
    except DescriptionError as exc:
        raise DescriptionError(f"{source}: {exc}") from exc


def description_for_scenario(scenario: Scenario) -> RobotDescription:
    """The robot of a scenario: the default description with the scenario's
    ``robot:`` overrides, after checking ``initial.joints`` against it.

    Errors name the field (``robot.radius: ...``, ``initial.joints: ...``).
    """
    desc = load_description(overrides=scenario.robot)
    joints = scenario.initial.joints
    if joints is not None:
        if len(joints) != desc.n_joints:
            raise DescriptionError(f"initial.joints: the robot has {desc.n_joints} joints, "
                                   f"got {len(joints)} angles")
        for i, (q, spec) in enumerate(zip(joints, desc.joints)):
            if not spec.lower <= q <= spec.upper:
                raise DescriptionError(f"initial.joints[{i}]: {q} is outside the limits of "
                                       f"{joint_name(i + 1)}, [{spec.lower}, {spec.upper}]")
    return desc


def description_from_dict(data: dict[str, Any], where: str = "robot") -> RobotDescription:
    """Validate a description mapping; errors name the field, e.g. ``robot.radius``."""
    known = {"radius", "link_lengths", "base_link", "fluid_density", "joints",
             "thrusters", "caps", "hydrodynamics"}
    for key in data:
        if key not in known:
            raise DescriptionError(f"{where}.{key}: unknown field (known: {sorted(known)})")
    for key in known:
        if key not in data:
            raise DescriptionError(f"{where}.{key}: missing")
    radius = _positive(data["radius"], f"{where}.radius", MAX_LENGTH, "m")
    density = _positive(data["fluid_density"], f"{where}.fluid_density", MAX_DENSITY, "kg/m^3")
    lengths = data["link_lengths"]
    if not isinstance(lengths, list) or len(lengths) < 2:
        raise DescriptionError(f"{where}.link_lengths: must be a list of at least 2 lengths")
    lengths = tuple(_positive(v, f"{where}.link_lengths[{i}]", MAX_LENGTH, "m")
                    for i, v in enumerate(lengths))
    n_links = len(lengths)
    base = data["base_link"]
    if not isinstance(base, int) or isinstance(base, bool) or not 0 <= base < n_links:
        raise DescriptionError(f"{where}.base_link: must be a link index in [0, {n_links - 1}], got {base!r}")

    joints_raw = _list(data["joints"], f"{where}.joints")
    if len(joints_raw) != n_links - 1:
        raise DescriptionError(
            f"{where}.joints: need {n_links - 1} joints for {n_links} links, got {len(joints_raw)}")
    joints = tuple(_joint(j, f"{where}.joints[{i}]") for i, j in enumerate(joints_raw))

    thrusters = tuple(_thruster(t, f"{where}.thrusters[{i}]", n_links)
                      for i, t in enumerate(_list(data["thrusters"], f"{where}.thrusters")))
    caps = tuple(_cap(c, f"{where}.caps[{i}]", n_links)
                 for i, c in enumerate(_list(data["caps"], f"{where}.caps")))
    reserved = ({BASE_FRAME, END_EFFECTOR_FRAME, REAR_FRAME}
                | {link_name(i) for i in range(n_links)}
                | {joint_name(i) for i in range(1, n_links)}
                | {joint_frame_name(i) for i in range(1, n_links)})
    fields = ([(f"{where}.thrusters[{i}].name", t.name) for i, t in enumerate(thrusters)]
              + [(f"{where}.caps[{i}].name", c.name) for i, c in enumerate(caps)])
    first: dict[str, str] = {}
    for field_name, name in fields:
        if name in reserved:
            raise DescriptionError(f"{field_name}: {name!r} is reserved for a link, joint or tip frame")
        if name in first:
            raise DescriptionError(f"{field_name}: {name!r} is already the name of {first[name]}")
        first[name] = field_name.rsplit(".", 1)[0]
    drag, strip = _hydrodynamics(data["hydrodynamics"], f"{where}.hydrodynamics")
    return RobotDescription(radius=radius, link_lengths=lengths, base_link=base,
                            fluid_density=density, joints=joints,
                            thrusters=thrusters, caps=caps, drag_model=drag, strip=strip)


def _number(value: Any, where: str, bound: float, unit: str) -> float:
    """A finite number within +-``bound`` (``MAX_LENGTH`` and the others above)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DescriptionError(f"{where}: must be a number, got {value!r}")
    try:
        x = float(value)
    except OverflowError:                # an integer too large for a float
        x = math.inf
    if not math.isfinite(x):
        raise DescriptionError(f"{where}: must be finite, got {value!r}")
    problem = out_of_bound(x, bound, unit)
    if problem is not None:
        raise DescriptionError(f"{where}: {problem}")
    return x


def _positive(value: Any, where: str, bound: float, unit: str) -> float:
    x = _number(value, where, bound, unit)
    if x <= 0.0:
        raise DescriptionError(f"{where}: must be > 0, got {x}")
    return x


def _list(value: Any, where: str) -> list:
    if not isinstance(value, list):
        raise DescriptionError(f"{where}: must be a list, got {type(value).__name__}")
    return value


def _vec3(value: Any, where: str, bound: float, unit: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise DescriptionError(f"{where}: must be a list of 3 numbers, got {value!r}")
    return tuple(_number(v, f"{where}[{i}]", bound, unit)  # type: ignore[return-value]
                 for i, v in enumerate(value))


def _mapping(value: Any, where: str, required: set[str], optional: set[str] = frozenset()) -> dict:
    if not isinstance(value, dict):
        raise DescriptionError(f"{where}: must be a mapping, got {value!r}")
    for key in value:
        if key not in required | optional:
            raise DescriptionError(f"{where}.{key}: unknown field")
    for key in required:
        if key not in value:
            raise DescriptionError(f"{where}.{key}: missing")
    return value


def _link_index(value: Any, where: str, n_links: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n_links:
        raise DescriptionError(f"{where}: must be a link index in [0, {n_links - 1}], got {value!r}")
    return value


def _joint(value: Any, where: str) -> JointSpec:
    d = _mapping(value, where, {"axis", "lower", "upper", "velocity", "effort"})
    if d["axis"] not in ("y", "z"):
        raise DescriptionError(f"{where}.axis: must be 'y' (pitch) or 'z' (yaw), got {d['axis']!r}")
    lower = _number(d["lower"], f"{where}.lower", math.pi, "rad")
    upper = _number(d["upper"], f"{where}.upper", math.pi, "rad")
    if not lower < 0.0 < upper:
        raise DescriptionError(f"{where}: limits must satisfy lower < 0 < upper, got [{lower}, {upper}]")
    return JointSpec(axis=d["axis"], lower=lower, upper=upper,
                     velocity=_positive(d["velocity"], f"{where}.velocity", MAX_JOINT_RATE, "rad/s"),
                     effort=_positive(d["effort"], f"{where}.effort", MAX_EFFORT, "N m"))


def _thruster(value: Any, where: str, n_links: int) -> ThrusterSpec:
    d = _mapping(value, where, {"name", "link", "position", "max_thrust"}, {"rpy"})
    if not isinstance(d["name"], str) or not d["name"]:
        raise DescriptionError(f"{where}.name: must be a non-empty string")
    return ThrusterSpec(name=d["name"], link=_link_index(d["link"], f"{where}.link", n_links),
                        position=_vec3(d["position"], f"{where}.position", MAX_LENGTH, "m"),
                        rpy=_vec3(d.get("rpy", [0.0, 0.0, 0.0]), f"{where}.rpy", MAX_ANGLE, "rad"),
                        max_thrust=_positive(d["max_thrust"], f"{where}.max_thrust", MAX_EFFORT, "N"))


def _hydrodynamics(value: Any, where: str) -> tuple[str, StripCoefficients]:
    """The drag model's name and the strip model's coefficients (bounded: a drag
    coefficient above 10 or a skin friction above 0.1 is not water)."""
    d = _mapping(value, where, {"drag", "normal_drag", "skin_friction", "end_drag", "stations"})
    if d["drag"] not in DRAG_MODELS:
        raise DescriptionError(f"{where}.drag: must be one of {list(DRAG_MODELS)}, got {d['drag']!r}")
    stations = d["stations"]
    if isinstance(stations, bool) or not isinstance(stations, int) or not 1 <= stations <= 16:
        raise DescriptionError(f"{where}.stations: must be an integer in [1, 16], got {stations!r}")
    bounds = {"normal_drag": 10.0, "skin_friction": 0.1, "end_drag": 10.0}
    values = {}
    for key, bound in bounds.items():
        x = _number(d[key], f"{where}.{key}", bound, "")
        if not 0.0 <= x <= bound:
            raise DescriptionError(f"{where}.{key}: must be in [0, {bound}], got {x}")
        values[key] = x
    return d["drag"], StripCoefficients(stations=stations, **values)


def _cap(value: Any, where: str, n_links: int) -> CapSpec:
    d = _mapping(value, where, {"name", "link", "position"})
    if not isinstance(d["name"], str) or not d["name"]:
        raise DescriptionError(f"{where}.name: must be a non-empty string")
    return CapSpec(name=d["name"], link=_link_index(d["link"], f"{where}.link", n_links),
                   position=_vec3(d["position"], f"{where}.position", MAX_LENGTH, "m"))
