"""The scenario file: schema as typed dataclasses, and a validating loader.

A scenario is one YAML file (docs/running.md, "Scenarios", has the full schema)::

    name: single_obstacle
    mode: path_following | collision_avoidance
    duration: 120.0                 # s of simulated time, upper bound
    robot: {}                       # overrides of the default robot description
    initial: {position: [x, y, z], rpy: [r, p, y], joints: [..]}
    path: {waypoints: [[x, y, z], ...], speed: 0.5}     # path_following
    goal: [x, y, z]                 # collision_avoidance: end-effector target
    obstacles: [...]                # cylinder, box, sphere, compound; world frame
    current: [vx, vy, vz]           # water current in world, m/s
    params: {<node name>: {<parameter>: <value>}}
    stop: {goal_tolerance: 0.2, path_complete: true}

Every error names the offending field, e.g.
``obstacles[2].radius: must be > 0, got -1.0``; errors from
:func:`load_scenario` are prefixed with the file's path. Checked here: types,
finiteness, the physical bounds of :mod:`.limits` (``goal[0]: outside +-1e+04 m,
got 1e+300``), unknown and duplicate keys, mode-dependent fields, degenerate
paths, node names and ROS parameter types in ``params``. Numbers follow YAML
1.2, so ``1e308`` is a number, not the string YAML 1.1 makes of it. The
``robot`` overrides and ``initial.joints`` need the robot description and are
checked by ``usm_sim.description.description_for_scenario`` (which
``usm_sim.scenarios.open_scenario`` calls, before any node starts).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .contract import NODE_NAMES
from .limits import MAX_ANGLE, MAX_COORDINATE, MAX_DURATION, MAX_OBSTACLE_SIZE, MAX_SPEED, out_of_bound

MODES = ("path_following", "collision_avoidance")
PRIMITIVES = ("cylinder", "box", "sphere")


class ScenarioError(ValueError):
    """The scenario file is invalid; the message names the field."""


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Primitive:
    """A cylinder (axis along its frame's z), box or sphere in ``world``."""
    type: str
    position: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)
    radius: float | None = None            # cylinder, sphere
    length: float | None = None            # cylinder
    size: Vec3 | None = None               # box: full edge lengths


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: a primitive, or a compound of primitives (section 5.4.1)."""
    parts: tuple[Primitive, ...]
    compound: bool = False


@dataclass(frozen=True)
class InitialState:
    position: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    joints: tuple[float, ...] | None = None


@dataclass(frozen=True)
class PathSpec:
    waypoints: tuple[Vec3, ...]
    speed: float


@dataclass(frozen=True)
class StopSpec:
    goal_tolerance: float | None = None    # m, end-effector to goal
    path_complete: bool = False            # stop when the guidance reports it


@dataclass(frozen=True)
class Scenario:
    name: str
    mode: str
    duration: float
    initial: InitialState
    robot: dict[str, Any] = field(default_factory=dict)
    path: PathSpec | None = None
    goal: Vec3 | None = None
    obstacles: tuple[Obstacle, ...] = ()
    current: Vec3 = (0.0, 0.0, 0.0)
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    stop: StopSpec = StopSpec()
    source: str = ""                        # file it was loaded from
    description: str = ""                   # free text, optional


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects a key given twice in one mapping (YAML itself
    would silently keep the last one)."""


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False):
    seen: set = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        line = key_node.start_mark.line + 1
        try:
            repeated = key in seen
        except TypeError:                # a list or mapping as a key
            raise ScenarioError(f"line {line}: a key must be a plain value (a string or a number)") from None
        if repeated:
            raise ScenarioError(f"{key}: given twice (line {line})")
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_unique_mapping)
# YAML 1.2 floats: PyYAML (YAML 1.1) needs a dot, and reads 1e308 as a string.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def parse_yaml(text: str) -> Any:
    """YAML as scenarios read it: safe, no repeated keys, YAML 1.2 numbers.
    Raises yaml.YAMLError or ScenarioError (a repeated or unhashable key)."""
    return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a safe loader)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; ScenarioError names the file and field."""
    path = Path(path)
    try:
        data = parse_yaml(path.read_text())
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a folder, not a scenario file") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a text (UTF-8) file: byte {exc.start} is "
                            f"{exc.object[exc.start:exc.start + 1]!r}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from exc
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from exc
    try:
        return scenario_from_dict(data, source=str(path))
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from exc


def scenario_from_dict(data: Any, source: str = "") -> Scenario:
    """Validate a parsed scenario mapping (see the module docstring)."""
    d = _mapping(data, "scenario", required={"name", "mode", "duration"},
                 optional={"robot", "initial", "path", "goal", "obstacles", "current",
                           "params", "stop", "description"})
    name = d["name"]
    if not isinstance(name, str) or not name.strip():
        raise ScenarioError(f"name: must be a non-empty string, got {name!r}")
    description = d.get("description") or ""
    if not isinstance(description, str):
        raise ScenarioError(f"description: must be a string, got {description!r}")
    mode = d["mode"]
    if mode not in MODES:
        raise ScenarioError(f"mode: must be one of {list(MODES)}, got {mode!r}")
    duration = _positive(d["duration"], "duration", MAX_DURATION, "s")
    robot = d.get("robot") or {}
    if not isinstance(robot, dict):
        raise ScenarioError(f"robot: must be a mapping, got {type(robot).__name__}")

    path = _path(d["path"], "path") if d.get("path") is not None else None
    goal = _vec3(d["goal"], "goal", MAX_COORDINATE, "m") if d.get("goal") is not None else None
    if mode == "path_following" and path is None:
        raise ScenarioError("path: required when mode is path_following")
    if mode == "collision_avoidance" and goal is None:
        raise ScenarioError("goal: required when mode is collision_avoidance")

    obstacles_raw = d.get("obstacles") or []
    if not isinstance(obstacles_raw, list):
        raise ScenarioError(f"obstacles: must be a list, got {type(obstacles_raw).__name__}")
    obstacles = tuple(_obstacle(o, f"obstacles[{i}]") for i, o in enumerate(obstacles_raw))

    stop_raw = _mapping(d.get("stop") or {}, "stop", optional={"goal_tolerance", "path_complete"})
    tol = stop_raw.get("goal_tolerance")
    complete = stop_raw.get("path_complete", False)
    if not isinstance(complete, bool):
        raise ScenarioError(f"stop.path_complete: must be true or false, got {complete!r}")
    if complete and path is None:
        raise ScenarioError("stop.path_complete: needs a path")
    if tol is not None and goal is None:
        raise ScenarioError("stop.goal_tolerance: needs a goal")
    stop = StopSpec(goal_tolerance=None if tol is None else _positive(tol, "stop.goal_tolerance",
                                                                      MAX_COORDINATE, "m"),
                    path_complete=complete)

    return Scenario(
        name=name, mode=mode, duration=duration, robot=robot,
        initial=_initial(d.get("initial") or {}, "initial"), path=path, goal=goal,
        obstacles=obstacles, current=_current(d.get("current")),
        params=validate_params(d.get("params") or {}, "params"), stop=stop, source=source,
        description=description)


# -- field validators ------------------------------------------------------------
def _mapping(value: Any, where: str, required: set[str] = frozenset(),
             optional: set[str] = frozenset()) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: must be a mapping, got {value!r}")
    for key in value:
        if key not in required | optional:
            allowed = sorted(required | optional)
            raise ScenarioError(f"{_join(where, key)}: unknown field (allowed: {allowed})")
    for key in sorted(required):
        if key not in value:
            raise ScenarioError(f"{_join(where, key)}: missing")
    return value


def _join(where: str, key: str) -> str:
    return key if where == "scenario" else f"{where}.{key}"


def _number(value: Any, where: str, bound: float | None = None, unit: str = "") -> float:
    """A finite number, within +-``bound`` when one is given."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: must be a number, got {value!r}")
    try:
        x = float(value)
    except OverflowError:                # an integer too large for a float
        x = math.inf
    if not math.isfinite(x):
        raise ScenarioError(f"{where}: must be finite, got {value!r}")
    problem = None if bound is None else out_of_bound(x, bound, unit)
    if problem is not None:
        raise ScenarioError(f"{where}: {problem}")
    return x


def _positive(value: Any, where: str, bound: float | None = None, unit: str = "") -> float:
    x = _number(value, where, bound, unit)
    if x <= 0.0:
        raise ScenarioError(f"{where}: must be > 0, got {x}")
    return x


def _vec3(value: Any, where: str, bound: float | None = None, unit: str = "") -> Vec3:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ScenarioError(f"{where}: must be a list of 3 numbers, got {value!r}")
    return tuple(_number(v, f"{where}[{i}]", bound, unit)  # type: ignore[return-value]
                 for i, v in enumerate(value))


def _current(value: Any) -> Vec3:
    if value is None:
        return (0.0, 0.0, 0.0)
    current = _vec3(value, "current", MAX_SPEED, "m/s")
    problem = out_of_bound(math.hypot(*current), MAX_SPEED, "m/s")
    if problem is not None:
        raise ScenarioError(f"current: speed {problem}")
    return current


def _initial(value: Any, where: str) -> InitialState:
    d = _mapping(value, where, optional={"position", "rpy", "joints"})
    joints = d.get("joints")
    if joints is not None:
        if not isinstance(joints, list):
            raise ScenarioError(f"{where}.joints: must be a list of angles, got {joints!r}")
        joints = tuple(_number(v, f"{where}.joints[{i}]", MAX_ANGLE, "rad")
                       for i, v in enumerate(joints))
    return InitialState(
        position=_vec3(d.get("position", [0.0, 0.0, 0.0]), f"{where}.position", MAX_COORDINATE, "m"),
        rpy=_vec3(d.get("rpy", [0.0, 0.0, 0.0]), f"{where}.rpy", MAX_ANGLE, "rad"),
        joints=joints)


def _path(value: Any, where: str) -> PathSpec:
    d = _mapping(value, where, required={"waypoints"}, optional={"speed"})
    raw = d["waypoints"]
    if not isinstance(raw, list):
        raise ScenarioError(f"{where}.waypoints: must be a list of [x, y, z], got {raw!r}")
    waypoints = tuple(_vec3(w, f"{where}.waypoints[{i}]", MAX_COORDINATE, "m")
                      for i, w in enumerate(raw))
    if len(waypoints) < 2:
        raise ScenarioError(f"{where}.waypoints: need at least 2 waypoints, got {len(waypoints)}")
    for i in range(1, len(waypoints)):
        if math.dist(waypoints[i], waypoints[i - 1]) < 1e-6:
            raise ScenarioError(f"{where}.waypoints[{i}]: repeats the previous waypoint")
    return PathSpec(waypoints=waypoints,
                    speed=_positive(d.get("speed", 0.5), f"{where}.speed", MAX_SPEED, "m/s"))


def validate_params(value: Any, where: str) -> dict[str, dict[str, Any]]:
    """{node name: {parameter: value}}; values must be ROS parameter values
    (bool, int, float, string, or a non-empty list of one of those). Also the
    check of the runner's ``--set`` overrides."""
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: must be a mapping of node name to parameters, got {value!r}")
    for node, params in value.items():
        if node not in NODE_NAMES:
            raise ScenarioError(f"{where}.{node}: unknown node (nodes: {list(NODE_NAMES)})")
        if not isinstance(params, dict):
            raise ScenarioError(f"{where}.{node}: must be a mapping of parameter to value, got {params!r}")
        for key, v in params.items():
            field_name = f"{where}.{node}.{key}"
            if not isinstance(key, str) or not key:
                raise ScenarioError(f"{field_name}: parameter names must be strings")
            items = v if isinstance(v, list) else [v]
            if not items or any(isinstance(x, (dict, list)) or x is None for x in items):
                raise ScenarioError(f"{field_name}: must be a bool, int, float, string or a "
                                    f"non-empty list of them, got {v!r}")
            kinds = {bool if isinstance(x, bool) else type(x) for x in items}
            if len(kinds) > 1 and kinds != {int, float}:
                raise ScenarioError(f"{field_name}: a list must hold one type, got {v!r}")
            if any(isinstance(x, float) and not math.isfinite(x) for x in items):
                raise ScenarioError(f"{field_name}: must be finite, got {v!r}")
    return value


def _primitive(value: Any, where: str) -> Primitive:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: must be a mapping with a type, got {value!r}")
    if "type" not in value:
        raise ScenarioError(f"{where}.type: missing (one of {list(PRIMITIVES) + ['compound']})")
    kind = value["type"]
    fields = {"cylinder": ({"radius", "length"}, {"rpy"}),
              "box": ({"size"}, {"rpy"}),
              "sphere": ({"radius"}, set())}
    if kind not in fields:
        raise ScenarioError(f"{where}.type: must be one of {list(PRIMITIVES)}, got {kind!r}")
    required, optional = fields[kind]
    d = _mapping(value, where, required=required | {"type", "position"}, optional=optional)
    size = None
    if "size" in d:
        size = _vec3(d["size"], f"{where}.size", MAX_OBSTACLE_SIZE, "m")
        for i, s in enumerate(size):
            if s <= 0.0:
                raise ScenarioError(f"{where}.size[{i}]: must be > 0, got {s}")
    return Primitive(
        type=kind, position=_vec3(d["position"], f"{where}.position", MAX_COORDINATE, "m"),
        rpy=_vec3(d.get("rpy", [0.0, 0.0, 0.0]), f"{where}.rpy", MAX_ANGLE, "rad"),
        radius=(_positive(d["radius"], f"{where}.radius", MAX_OBSTACLE_SIZE, "m")
                if "radius" in d else None),
        length=(_positive(d["length"], f"{where}.length", MAX_OBSTACLE_SIZE, "m")
                if "length" in d else None),
        size=size)


def _obstacle(value: Any, where: str) -> Obstacle:
    if isinstance(value, dict) and value.get("type") == "compound":
        d = _mapping(value, where, required={"type", "parts"})
        parts = d["parts"]
        if not isinstance(parts, list) or not parts:
            raise ScenarioError(f"{where}.parts: must be a non-empty list of primitives")
        return Obstacle(parts=tuple(_primitive(p, f"{where}.parts[{i}]")
                                    for i, p in enumerate(parts)), compound=True)
    return Obstacle(parts=(_primitive(value, where),))
