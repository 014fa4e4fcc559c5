"""The node graph as data: every node, its executable, what it publishes, and which
controllers a scenario runs.

Names and topics come from :mod:`usm_msgs_py.contract`; this module only says how
they are put together. A node's executable, its ROS node name and its module
share one name (``wlos_guidance``: ``ros2 run usm_guidance wlos_guidance`` starts
node ``wlos_guidance`` from ``usm_guidance/wlos_guidance.py``).

Modes (drawn in the README, described in ``docs/architecture.md``):

* ``path_following``: WLOS guidance and the configuration controller drive the
  dynamic controller and the thrust allocation;
* ``collision_avoidance``: the CA planner drives them towards a goal;
* a path-following scenario with obstacles inserts the CA planner as the
  whole-body filter between the guidance and the dynamic controller: the
  guidance's commands are remapped to ``contract.GUIDANCE_REMAPS``' topics,
  which the filter takes as its lowest tasks (``follow_guidance``).
"""
from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field

from usm_msgs_py import contract as c
from usm_msgs_py.scenario import Scenario

SIM = c.SIM_NODE
RECORDER = c.RECORDER_NODE


@dataclass(frozen=True)
class NodeSpec:
    """A node of the graph: its package, class, the topics it publishes, and the one
    of them whose publisher shows that it is up (its model built)."""
    name: str
    package: str
    node_class: str
    publishes: tuple[str, ...] = ()
    ready_topic: str | None = None

    @property
    def executable(self) -> str:
        return self.name

    @property
    def module(self) -> str:
        return f"{self.package}.{self.name}"

    def __post_init__(self) -> None:
        if self.ready_topic is not None and self.ready_topic not in self.publishes:
            raise ValueError(f"{self.name}: ready topic {self.ready_topic} is not published")


def _node(name: str, package: str, node_class: str, ready_topic: str | None = None) -> NodeSpec:
    return NodeSpec(name, package, node_class, c.PUBLISHED_BY[name], ready_topic)


NODES: dict[str, NodeSpec] = {spec.name: spec for spec in (
    _node(SIM, "usm_sim", "SimNode"),
    _node(RECORDER, "usm_msgs_py", "RecorderNode"),
    _node(c.WLOS_NODE, "usm_guidance", "WlosNode", c.CMD_VEL),
    _node(c.CONFIGURATION_NODE, "usm_guidance", "ConfigurationControllerNode", c.JOINT_CMD),
    _node(c.CA_PLANNER_NODE, "usm_guidance", "CaPlannerNode", c.CMD_VEL),
    _node(c.DYNAMIC_CONTROLLER_NODE, "usm_motion_control", "DynamicControllerNode",
          c.WRENCH_CMD),
    _node(c.THRUST_ALLOCATION_NODE, "usm_motion_control", "ThrustAllocationNode",
          c.THRUST_CMD),
)}
# not graph nodes: the composed container and the optional Foxglove bridge
COMPOSED = NodeSpec("usm_composed", "usm_bringup", "")
FOXGLOVE = NodeSpec("usm_foxglove", "usm_guidance", "FoxgloveNode")

# mode -> controllers in data-flow order (upstream first)
CONTROLLERS: dict[str, tuple[str, ...]] = {
    "path_following": (c.WLOS_NODE, c.CONFIGURATION_NODE, c.DYNAMIC_CONTROLLER_NODE,
                       c.THRUST_ALLOCATION_NODE),
    "collision_avoidance": (c.CA_PLANNER_NODE, c.DYNAMIC_CONTROLLER_NODE,
                            c.THRUST_ALLOCATION_NODE),
}
_GUIDANCE = CONTROLLERS["path_following"][:2]
FILTERED_PATH_FOLLOWING = (*_GUIDANCE, c.CA_PLANNER_NODE, *CONTROLLERS["path_following"][2:])
FILTER_REMAPS = {name: dict(c.GUIDANCE_REMAPS) for name in _GUIDANCE}


@dataclass(frozen=True)
class Graph:
    """The controllers a scenario runs (in data-flow order) and their topic remaps."""
    controllers: tuple[str, ...]
    remaps: dict[str, dict[str, str]] = field(default_factory=dict)

    def ros_args(self, node: str) -> list[str]:
        """``-r node:from:=to`` for each remap of ``node`` (node-scoped: composed-safe)."""
        return [a for old, new in self.remaps.get(node, {}).items()
                for a in ("-r", f"{node}:{old}:={new}")]

    def topic(self, node: str, topic: str) -> str:
        return self.remaps.get(node, {}).get(topic, topic)

    def published_by(self, node: str) -> tuple[str, ...]:
        return tuple(self.topic(node, t) for t in NODES[node].publishes)

    def ready_topic(self, node: str) -> str:
        """The remapped topic whose publisher shows that controller ``node`` is up."""
        return self.topic(node, NODES[node].ready_topic)

    def nodes(self) -> tuple[str, ...]:
        """Every node the graph starts: the recorder, the controllers, the simulator."""
        return (RECORDER, *self.controllers, SIM)


def graph_of(scenario: Scenario) -> Graph:
    """The scenario mode's controllers; path following among obstacles adds the filter."""
    if scenario.mode == "path_following" and scenario.obstacles:
        return Graph(FILTERED_PATH_FOLLOWING, FILTER_REMAPS)
    return Graph(CONTROLLERS[scenario.mode])


def missing_nodes(graph: Graph) -> list[str]:
    """The nodes of ``graph`` whose module is not installed."""
    return [n for n in graph.nodes() if not _installed(NODES[n].module)]


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:           # its package is not installed
        return False
