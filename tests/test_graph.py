"""usm_bringup.graph: the graph as data agrees with the contract, and which controllers
a scenario runs."""
from __future__ import annotations

import pytest

from usm_bringup import graph as g
from usm_msgs_py import contract
from usm_sim.scenarios import open_scenario


def test_every_node_has_one_name_and_publishes_its_contract_row():
    """Executable, ROS node and module share the node's name; the topics are contract.py's."""
    assert set(g.NODES) == set(contract.NODE_NAMES)
    for name, spec in g.NODES.items():
        assert spec.executable == name and spec.module == f"{spec.package}.{name}"
        assert spec.publishes == contract.PUBLISHED_BY[name]
    for controllers in (*g.CONTROLLERS.values(), g.FILTERED_PATH_FOLLOWING):
        assert all(g.NODES[n].ready_topic in g.NODES[n].publishes for n in controllers)
    with pytest.raises(ValueError, match="ready topic"):
        g.NodeSpec("x", "usm_guidance", "X", (contract.LOS,), contract.CMD_VEL)


def test_each_topic_has_one_publisher_in_every_graph():
    """The start-up gate takes a recorded message on a topic for its publisher: so in
    every graph each topic but /usm/status has one publisher."""
    graphs = [g.Graph(c) for c in g.CONTROLLERS.values()]
    graphs.append(g.Graph(g.FILTERED_PATH_FOLLOWING, g.FILTER_REMAPS))
    for graph in graphs:
        topics = [t for n in graph.nodes() for t in graph.published_by(n) if t != contract.STATUS]
        assert len(topics) == len(set(topics)), graph.controllers


def test_path_following_among_obstacles_adds_the_filter():
    """A path-following scenario with obstacles runs the CA planner as the guidance's
    filter; the guidance's commands are remapped by node-scoped rules; without obstacles,
    and in collision avoidance, the graph is the mode's own."""
    survey = g.graph_of(open_scenario("survey_with_obstacle"))
    assert survey.controllers == g.FILTERED_PATH_FOLLOWING
    assert survey.ros_args("wlos_guidance") == [
        "-r", f"wlos_guidance:{contract.CMD_VEL}:={contract.NOMINAL_CMD_VEL}",
        "-r", f"wlos_guidance:{contract.JOINT_CMD}:={contract.NOMINAL_JOINT_CMD}"]
    assert survey.ros_args("ca_planner") == []
    assert contract.NOMINAL_JOINT_CMD in survey.published_by("configuration_controller")
    assert survey.ready_topic("configuration_controller") == contract.NOMINAL_JOINT_CMD
    assert survey.ready_topic("ca_planner") == contract.CMD_VEL
    for name, mode in (("straight_line", "path_following"), ("cluttered", "collision_avoidance")):
        graph = g.graph_of(open_scenario(name))
        assert graph.controllers == g.CONTROLLERS[mode] and graph.remaps == {}
        assert graph.nodes() == (g.RECORDER, *g.CONTROLLERS[mode], g.SIM)


def test_missing_nodes_names_modules_that_are_not_installed(monkeypatch):
    graph = g.Graph(g.CONTROLLERS["collision_avoidance"])
    assert g.missing_nodes(graph) == []
    spec = g.NODES["ca_planner"]
    monkeypatch.setitem(g.NODES, "ca_planner", g.NodeSpec(
        spec.name, "usm_not_written_yet", spec.node_class, spec.publishes, spec.ready_topic))
    assert g.missing_nodes(graph) == ["ca_planner"]
